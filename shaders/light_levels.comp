// AFM light pass for the levels map (shaders/levels.glsl): per texel, march the light ray
// through the medium box, find where the medium starts and ends and the optical depth it
// reaches, then march again recording where T crosses each level. Extinction is taken
// constant over each light step (its midpoint value; stiff steps are split), so tau is linear
// within a step and the crossings are exact under that assumption. A second dispatch (fillPass) gives texels
// whose ray misses the medium the mean knots of their non-empty neighbours: their T is 1
// either way, but bilinear blending at the medium's silhouette then moves knots sideways
// instead of toward an arbitrary depth.
#include "common.glsl"
#include "levels.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba16, binding = 0) uniform image2DArray mapImage;

uniform int lightIndex;
uniform int lightSteps;
uniform int fillPass;

void store(ivec3 texel, int base, float channels[CHANNELS]) {
  for (int l = 0; l < LEVEL_LAYERS; ++l)
    imageStore(mapImage, ivec3(texel.xy, base + l),
               clamp(vec4(channels[4 * l], channels[4 * l + 1], channels[4 * l + 2], channels[4 * l + 3]), 0.0, 1.0));
}

void fillEmpty(ivec3 texel, int base, int size) {
  if (imageLoad(mapImage, ivec3(texel.xy, base)).z > 0.0) return;
  float channels[CHANNELS];
  for (int c = 0; c < CHANNELS; ++c) channels[c] = 0.0;
  float found = 0.0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 q = texel.xy + ivec2(dx, dy);
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ivec2(size)))) continue;
      if (imageLoad(mapImage, ivec3(q, base)).z <= 0.0) continue;
      found += 1.0;
      for (int l = 0; l < LEVEL_LAYERS; ++l) {
        vec4 v = imageLoad(mapImage, ivec3(q, base + l));
        for (int k = 0; k < 4; ++k) channels[4 * l + k] += v[k];
      }
    }
  if (found == 0.0) return;
  for (int c = 0; c < CHANNELS; ++c) channels[c] /= found;
  channels[2] = 0.0;  // still no attenuation: only the knots' depths are borrowed
  store(texel, base, channels);
}

void main() {
  LightData L = lights[lightIndex];
  ivec3 texel = ivec3(gl_GlobalInvocationID);
  int size = int(L.map.y);
  if (texel.x >= size || texel.y >= size) return;
  int base = texel.z * LEVEL_LAYERS;
  if (fillPass == 1) {
    fillEmpty(texel, base, size);
    return;
  }

  float channels[CHANNELS];
  for (int c = 0; c < CHANNELS; ++c) channels[c] = 0.0;
  vec3 o, d;
  texelRay(L, texel, o, d);
  vec2 box = boxInterval(o, d);
  // Perspective rays start at the light; ortho rays at the near plane (all of the box is ahead).
  float kin = L.params.z == 0.0 ? box.x : max(box.x, 0.0);
  float kout = box.y;
  if (!(kout > kin)) {
    store(texel, base, channels);
    return;
  }
  vec3 ov = (voxelFromLocal * vec4(o, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * d;
  float dt = (kout - kin) / float(lightSteps);

  // Two marches over the same samples. Pass 0: Kstart (the first sample with medium), Kend
  // (the end of the last one, or where tau reaches TAU_CUT) and the optical depth reached.
  // Pass 1: the depth of each knot j = 1 .. N - 1, where tau reaches knotTau(j, G).
  // A step whose optical depth could exceed STIFF_STEP is marched in SUBSTEPS parts, so a
  // medium that extinguishes the light within a step still gets its knots where they are.
  const float STIFF_STEP = 0.25;
  const int SUBSTEPS = 16;
  float kstart = -1.0, kend = kin, lastLevel = 0.0;
  float depthScale = 1.0 / L.map.w;
  int j = 1;
  float tauKnot = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    float tauBefore = 0.0;
    bool done = false;
    // llvmpipe ends an invocation's loops after 65535 iterations in all: at most this many
    // substeps a pass, the same in both passes, keeps both within it at 4096 light steps.
    int substepBudget = 2048;
    for (int m = 0; m < lightSteps && !done; ++m) {
      float coarse = sigmaAtVoxel(ov + (kin + (float(m) + 0.5) * dt) * dv) * dt;
      // Stiff: the blocks at either end of the step could extinguish the light within it
      // (the midpoint alone can miss a dense front in the step's far half).
      float stiffest = max(blockMaxSigma(ov + (kin + float(m) * dt) * dv), blockMaxSigma(ov + (kin + float(m + 1) * dt) * dv));
      int parts = stiffest * dt > STIFF_STEP && substepBudget > 0 ? SUBSTEPS : 1;
      substepBudget -= parts - 1;
      float subDt = dt / float(parts);
      for (int n = 0; n < parts && !done; ++n) {
        float start = kin + float(m) * dt + float(n) * subDt;
        float dtau = parts == 1 ? coarse : sigmaAtVoxel(ov + (start + 0.5 * subDt) * dv) * subDt;
        if (!(dtau > 0.0)) continue;
        float tauAfter = tauBefore + dtau;
        if (pass == 0) {
          if (kstart < 0.0) kstart = start;
          done = tauAfter >= TAU_CUT;
          kend = done ? start + (TAU_CUT - tauBefore) / dtau * subDt : start + subDt;
        } else {
          while (j < LEVELS && tauAfter >= tauKnot) {
            channels[j + 2] = (start + (tauKnot - tauBefore) / dtau * subDt) * depthScale;
            ++j;
            tauKnot = knotTau(j, lastLevel);
          }
          done = j >= LEVELS;
        }
        tauBefore = min(tauAfter, TAU_CUT);
      }
    }
    if (pass == 1) break;
    lastLevel = levelOf(tauBefore);
    if (kstart < 0.0 || !(lastLevel > 0.0)) break;
    channels[0] = kstart * depthScale;
    channels[1] = kend * depthScale;
    channels[2] = lastLevel;
    for (int c = 3; c < CHANNELS; ++c) channels[c] = channels[1];  // knots the sums miss by rounding
    tauKnot = knotTau(1, lastLevel);
  }
  store(texel, base, channels);
}
