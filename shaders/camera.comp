// Camera pass: one view ray per pixel through solids and the medium. The light reaching each
// sample comes from the AFM (METHOD_AFM) or from a light march toward each light (METHOD_DUAL).
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba32f, binding = 0) uniform writeonly image2D outImage;

uniform vec3 cameraPosition;  // local frame
uniform vec3 cameraForward, cameraRight, cameraUp;
uniform float tanHalfFovY;
uniform ivec2 imageSize;
uniform int lightCount;
uniform vec3 albedo;
uniform float anisotropy;
uniform vec3 background;
uniform int transparent;
uniform float viewStepWorld;
uniform float lightStepWorld;  // dual
uniform int lightSteps;        // dual
uniform ivec3 blockCount;
uniform int maxIterations;

#ifdef METHOD_AFM
layout(binding = 2) uniform sampler2DArray lightMaps[MAX_LIGHTS];
layout(binding = SHADOW_MAP_BINDING) uniform sampler2DArray shadowMaps[MAX_LIGHTS];

// Optical depth at depth s reconstructed from one map texel.
float texelOpticalDepth(int i, ivec3 texel, int coefficientCount, float s) {
  vec4 range = texelFetch(lightMaps[i], texel, 0);  // Kin, Kcut, tau(Kcut)
  if (s <= range.x || !(range.y > range.x)) return 0.0;
  float x01 = (s - range.x) / (range.y - range.x);
  if (x01 >= 1.0) return range.z;
  // Chebyshev recurrence: cCur = cos(k pi x), starting at k = 0 with cos(-pi x) before it.
  float c1 = cos(PI * x01), cPrev = c1, cCur = 1.0;
  float tau = 0.0;
  for (int j = 0; j < coefficientCount / 4; ++j) {
    vec4 c = texelFetch(lightMaps[i], texel + ivec3(0, 0, 1 + j), 0);
    for (int k = 0; k < 4; ++k) {
      tau += c[k] * cCur * (j + k == 0 ? 0.5 : 1.0);
      float cNext = 2.0 * c1 * cCur - cPrev;
      cPrev = cCur;
      cCur = cNext;
    }
  }
  return clamp(tau, 0.0, range.z);
}

// Transmittance from x toward light i, read from its map; 1 where x is outside the map.
// Each texel's function is reconstructed before blending: texels cover different [Kin, Kcut]
// ranges, so blending their coefficients would mix unrelated functions.
float lightTransmittance(int i, vec3 x, bool inMap, vec3 uvFace, float s) {
  if (!inMap) return 1.0;
  LightData L = lights[i];
  int size = int(L.map.y);
  int coefficientCount = int(L.map.z);
  int layer = int(uvFace.z) * layersPerFace(L);
  vec2 texelPos = uvFace.xy * float(size) - 0.5;
  ivec2 base = ivec2(floor(texelPos));
  vec2 w = texelPos - vec2(base);
  float transmittance = 0.0;
  for (int k = 0; k < 4; ++k) {
    ivec2 offset = ivec2(k & 1, k >> 1);
    float weight = (offset.x == 1 ? w.x : 1.0 - w.x) * (offset.y == 1 ? w.y : 1.0 - w.y);
    if (weight == 0.0) continue;
    ivec3 texel = ivec3(clamp(base + offset, ivec2(0), ivec2(size - 1)), layer);
    transmittance += weight * exp(-texelOpticalDepth(i, texel, coefficientCount, s));
  }
  return transmittance;
}

// Visibility of light i from x through the solids: the shadow map inside its footprint, an
// exact ray cast outside it. `normal` offsets surface points against self-shadowing.
float lightVisibility(int i, vec3 x, vec3 normal, vec3 toLight, float distance, bool inMap, vec3 uvFace, float s,
                      float texelWorld) {
  if (solidCount == 0) return 1.0;
  if (!inMap) {
    vec3 n, a;
    vec3 start = x + normal * sceneEpsilon * 10.0;
    return solidHit(start, toLight, sceneEpsilon, distance, n, a) < distance ? 0.0 : 1.0;
  }
  vec2 size = vec2(textureSize(shadowMaps[i], 0).xy);
  float depth = texelFetch(shadowMaps[i], ivec3(min(uvFace.xy * size, size - 1.0), uvFace.z), 0).r;
  return s <= depth + 2.0 * texelWorld ? 1.0 : 0.0;
}
#endif

// Arriving light from light i at x, times its transmittance and visibility (no phase).
vec3 incidentLight(int i, vec3 x, vec3 normal, out vec3 toLight) {
  float distance;
  vec3 E = lightArrival(i, x, toLight, distance);
  if (all(equal(E, vec3(0.0)))) return E;
#ifdef METHOD_AFM
  vec3 uvFace;
  float s, texelWorld;
  // Surface points look up the map a little off the surface, against acne.
  vec3 probe = x;
  bool inMap = mapCoord(lights[i], probe, uvFace, s, texelWorld);
  if (dot(normal, normal) > 0.0) {
    probe = x + normal * 1.5 * texelWorld;
    inMap = mapCoord(lights[i], probe, uvFace, s, texelWorld);
  }
  float visibility = lightVisibility(i, probe, normal, toLight, distance, inMap, uvFace, s, texelWorld);
  if (visibility == 0.0) return vec3(0.0);
  return E * visibility * lightTransmittance(i, probe, inMap, uvFace, s);
#else
  vec3 n, a;
  vec3 start = x + normal * sceneEpsilon * 10.0;
  if (solidCount > 0 && solidHit(start, toLight, sceneEpsilon, distance, n, a) < distance) return vec3(0.0);
  vec2 box = boxInterval(start, toLight);
  float tEnd = min(box.y, distance);
  float tStart = max(box.x, 0.0);
  if (!(tEnd > tStart)) return E;
  vec3 ov = (voxelFromLocal * vec4(start, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * toLight;
  int steps = max(1, int(ceil((tEnd - tStart) / lightStepWorld)));
  float dt = (tEnd - tStart) / float(steps);
  float tau = 0.0;
  for (int m = 0; m < steps; ++m) tau += sigmaAtVoxel(ov + (tStart + (float(m) + 0.5) * dt) * dv);
  return E * exp(-tau * dt);
#endif
}

// Exit parameter of the empty-space block containing voxel position v (ray ov + t dv).
float blockExit(vec3 ov, vec3 dv, vec3 v) {
  vec3 lo = floor(v / float(BLOCK)) * float(BLOCK);
  vec3 hi = lo + float(BLOCK);
  vec3 tExit = max((lo - ov) / dv, (hi - ov) / dv);
  return min(min(tExit.x, tExit.y), tExit.z);
}

void main() {
  ivec2 pixel = ivec2(gl_GlobalInvocationID.xy);
  if (pixel.x >= imageSize.x || pixel.y >= imageSize.y) return;

  // Pinhole ray through the pixel centre; row 0 is the top of the image.
  vec2 ndc = (vec2(pixel) + 0.5) / vec2(imageSize) * 2.0 - 1.0;
  float aspect = float(imageSize.x) / float(imageSize.y);
  vec3 dir = normalize(cameraForward + tanHalfFovY * (ndc.x * aspect * cameraRight - ndc.y * cameraUp));
  vec3 origin = cameraPosition;

  // Solids bound the view ray.
  vec3 solidNormal, solidAlbedo;
  float tSolid = solidHit(origin, dir, 0.0, 1e30, solidNormal, solidAlbedo);
  bool hitSolid = tSolid < 1e30;

  // Medium: march [t0, t1] with exact per-step integration, skipping empty blocks.
  vec2 box = boxInterval(origin, dir);
  float t0 = max(box.x, 0.0), t1 = min(box.y, tSolid);
  vec3 radiance = vec3(0.0);
  float viewT = 1.0;
  if (t1 > t0) {
    vec3 ov = (voxelFromLocal * vec4(origin, 1.0)).xyz;
    vec3 dv = mat3(voxelFromLocal) * dir;
    float t = t0;
    for (int iteration = 0; iteration < maxIterations && t < t1 && viewT > 1e-4; ++iteration) {
      vec3 v = ov + t * dv;
      ivec3 block = clamp(ivec3(floor(v / float(BLOCK))), ivec3(0), blockCount - 1);
      if (texelFetch(blockMaxTex, block, 0).r == 0.0) {
        t = max(blockExit(ov, dv, v), t) + 1e-4 * viewStepWorld;
        continue;
      }
      float dt = min(viewStepWorld, t1 - t);
      vec3 x = origin + (t + 0.5 * dt) * dir;
      float sigma = sigmaAtVoxel(ov + (t + 0.5 * dt) * dv);
      t += dt;
      if (sigma <= 0.0) continue;
      vec3 inScatter = vec3(0.0);
      for (int i = 0; i < lightCount; ++i) {
        vec3 toLight;
        vec3 incident = incidentLight(i, x, vec3(0.0), toLight);
        inScatter += incident * henyeyGreenstein(dot(-toLight, -dir), anisotropy);
      }
      // Exact over the step for constant sigma: integral of sigma_s e^(-sigma s) = albedo (1 - e^(-sigma dt)).
      float absorbed = oneMinusExp(sigma * dt);
      radiance += viewT * albedo * inScatter * absorbed;
      viewT *= 1.0 - absorbed;
    }
  }

  // What lies behind the medium: a solid lit through the maps, or the background.
  vec3 behind = transparent == 1 ? vec3(0.0) : background;
  float alpha = transparent == 1 ? 1.0 - viewT : 1.0;
  if (hitSolid) {
    vec3 x = origin + tSolid * dir;
    vec3 n = dot(solidNormal, dir) > 0.0 ? -solidNormal : solidNormal;
    vec3 shaded = vec3(0.0);
    for (int i = 0; i < lightCount; ++i) {
      vec3 toLight;
      vec3 incident = incidentLight(i, x, n, toLight);
      shaded += incident * max(0.0, dot(n, toLight));
    }
    behind = solidAlbedo / PI * shaded;
    alpha = 1.0;
  }
  imageStore(outImage, pixel, vec4(max(radiance + viewT * behind, vec3(0.0)), clamp(alpha, 0.0, 1.0)));
}
