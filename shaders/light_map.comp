// AFM light pass: per map texel, the optical depth tau(s) of the light ray through the medium,
// projected onto DCT-II cosines over [Kstart, Kcut]: Kstart is where the medium starts
// along the ray (not the box face), and Kcut is where tau passes TAU_CUT (beyond it
// tau continues at the extinction found there, like a shadow-map test with a slope) or the box exit, so the
// cosines only have to fit the soft part of the function. Layer 0 of each face holds
// (Kstart, Kcut, tau at Kcut, sigma at Kcut); layers 1.. hold the coefficients, four per layer.
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba32f, binding = 0) uniform writeonly image2DArray mapImage;

uniform int lightIndex;
uniform int lightSteps;

void main() {
  LightData L = lights[lightIndex];
  ivec3 texel = ivec3(gl_GlobalInvocationID);
  int size = int(L.map.y);
  if (texel.x >= size || texel.y >= size) return;
  int base = texel.z * LAYERS_PER_FACE;

  vec3 o, d;
  texelRay(L, texel, o, d);
  vec2 box = boxInterval(o, d);
  // Perspective rays start at the light; ortho rays at the near plane (all of the box is ahead).
  float kin = L.params.z == 0.0 ? box.x : max(box.x, 0.0);
  float kout = box.y;
  vec4 coefficients[COEFFICIENTS / 4];  // a compile-time size, so the loops unroll into registers
  for (int j = 0; j < COEFFICIENTS / 4; ++j) coefficients[j] = vec4(0.0);
  if (!(kout > kin)) {
    for (int j = 0; j < LAYERS_PER_FACE; ++j) imageStore(mapImage, ivec3(texel.xy, base + j), vec4(0.0));
    return;
  }

  vec3 ov = (voxelFromLocal * vec4(o, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * d;

  // 1. Find Kstart, where the medium starts, and Kcut: march [Kin, Kout] until tau reaches TAU_CUT.
  float dt = (kout - kin) / float(lightSteps);
  float tau = 0.0, kstart = kout, kcut = kout, sigmaCut = 0.0;
  for (int m = 0; m < lightSteps; ++m) {
    float dtau = sigmaAtVoxel(ov + (kin + (float(m) + 0.5) * dt) * dv) * dt;
    if (dtau > 0.0 && kstart == kout) kstart = kin + max(float(m) - 0.5, 0.0) * dt;
    if (tau + dtau >= TAU_CUT) {
      // Locate the cut within this step on a finer grid: dense media pass TAU_CUT in a
      // fraction of a step, and the extinction there continues tau beyond Kcut.
      const int SUBSTEPS = 16;
      float subDt = dt / float(SUBSTEPS);
      float subStart = kin + float(m) * dt;
      for (int n = 0; n < SUBSTEPS; ++n) {
        float sigma = sigmaAtVoxel(ov + (subStart + (float(n) + 0.5) * subDt) * dv);
        if (sigma > 0.0 && tau + sigma * subDt >= TAU_CUT) {
          kcut = subStart + (float(n) + (TAU_CUT - tau) / (sigma * subDt)) * subDt;
          sigmaCut = sigma;
          break;
        }
        tau += sigma * subDt;
      }
      if (sigmaCut > 0.0) break;
      continue;  // the finer grid did not reach TAU_CUT here: tau holds its sum
    }
    tau += dtau;
  }

  // 2. Project tau over [Kstart, Kcut] with lightSteps midpoint samples.
  kin = min(kstart, kcut);
  dt = (kcut - kin) / float(lightSteps);
  tau = 0.0;
  for (int m = 0; m < lightSteps; ++m) {
    float x = (float(m) + 0.5) / float(lightSteps);
    float sigma = sigmaAtVoxel(ov + (kin + x * (kcut - kin)) * dv);
    float tauMid = tau + 0.5 * sigma * dt;
    tau += sigma * dt;
    // Chebyshev recurrence: cCur = cos(k pi x), starting at k = 0 with cos(-pi x) before it.
    float c1 = cos(PI * x), cPrev = c1, cCur = 1.0;
    for (int j = 0; j < COEFFICIENTS / 4; ++j) {
      vec4 cosines;
      for (int k = 0; k < 4; ++k) {
        cosines[k] = cCur;
        float cNext = 2.0 * c1 * cCur - cPrev;
        cPrev = cCur;
        cCur = cNext;
      }
      coefficients[j] += tauMid * cosines;
    }
  }
  float norm = 2.0 / float(lightSteps);
  imageStore(mapImage, ivec3(texel.xy, base), vec4(kin, kcut, tau, sigmaCut));
  for (int j = 0; j < COEFFICIENTS / 4; ++j) imageStore(mapImage, ivec3(texel.xy, base + 1 + j), norm * coefficients[j]);
}
