// AFM light pass: per map texel, the optical depth tau(s) of the light ray through the medium,
// projected onto DCT-II cosines over [Kstart, Kcut]: Kstart is where the medium starts
// along the ray (not the box face), and Kcut is where tau passes TAU_CUT (beyond it
// tau continues at the extinction found there, like a shadow-map test with a slope) or the box exit, so the
// cosines only have to fit the soft part of the function. Layer 0 of each face holds
// (Kstart, Kcut, tau at Kcut, sigma at Kcut), layer 1 the warp knots (common.glsl), layers 2..
// the coefficients, four per layer.
// The variants of docs/STABILITY.md: transmittanceBasis fits e^-tau instead of tau; cutAtTau 0
// fits up to the box exit; warp 0 fits in x itself; windowMode 1 applies Lanczos sigma
// factors, 2 the adaptive window.
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba32f, binding = 0) uniform writeonly image2DArray mapImage;

uniform int lightIndex;
uniform int lightSteps;
uniform int transmittanceBasis;
uniform int cutAtTau;
uniform int warp;
uniform int windowMode;           // 0 none, 1 Lanczos, 2 adaptive
uniform float monotoneTolerance;  // adaptive: largest rise of T allowed along the ray

// The largest rise of the reconstructed transmittance along the ray, checked at 3K points.
float largestRise(vec4 c[COEFFICIENTS / 4], float tauCut) {
  const int CHECKS = 3 * COEFFICIENTS;
  float lowest = 1.0, rise = 0.0;
  for (int p = 0; p < CHECKS; ++p) {
    float t = seriesTransmittance(c, (float(p) + 0.5) / float(CHECKS), transmittanceBasis == 1, tauCut);
    rise = max(rise, t - lowest);
    lowest = min(lowest, t);
  }
  return rise;
}

// Where tau, going from tauBefore by dtau over [s, s + ds], crosses the warp levels -ln(3/4),
// -ln(1/2) and -ln(1/4) first.
void noteCrossings(float tauBefore, float dtau, float s, float ds, inout vec3 crossings) {
  const vec3 LEVELS = vec3(0.2876821, 0.6931472, 1.3862944);
  for (int j = 0; j < 3; ++j)
    if (crossings[j] < 0.0 && tauBefore + dtau >= LEVELS[j])
      crossings[j] = s + ds * clamp((LEVELS[j] - tauBefore) / dtau, 0.0, 1.0);
}

// Window weight of coefficient k: Lanczos sinc(k / K), or the Gaussian exp(-b (k / K)^2).
float windowWeight(int k, float b) {
  float r = float(k) / float(COEFFICIENTS);
  if (windowMode == 1) return k == 0 ? 1.0 : sin(PI * r) / (PI * r);
  return exp(-b * r * r);
}

// Projects tau (or e^-tau) along ov + s dv, s in [kin, kin + length01], onto the cosines in the
// warped u with lightSteps midpoint samples; returns tau at the end.
float project(vec3 ov, vec3 dv, float kin, float length01, vec3 knots, out vec4 coefficients[COEFFICIENTS / 4]) {
  for (int j = 0; j < COEFFICIENTS / 4; ++j) coefficients[j] = vec4(0.0);
  float tau = 0.0;
  for (int m = 0; m < lightSteps; ++m) {
    float u = (float(m) + 0.5) / float(lightSteps);
    float ds = (warpToX(knots, float(m + 1) / float(lightSteps)) - warpToX(knots, float(m) / float(lightSteps))) * length01;
    float sigma = sigmaAtVoxel(ov + (kin + warpToX(knots, u) * length01) * dv);
    float tauMid = tau + 0.5 * sigma * ds;
    float value = transmittanceBasis == 1 ? exp(-tauMid) : tauMid;
    tau += sigma * ds;
    // Chebyshev recurrence: cCur = cos(k pi u), starting at k = 0 with cos(-pi u) before it.
    float c1 = cos(PI * u), cPrev = c1, cCur = 1.0;
    for (int j = 0; j < COEFFICIENTS / 4; ++j) {
      vec4 cosines;
      for (int k = 0; k < 4; ++k) {
        cosines[k] = cCur;
        float cNext = 2.0 * c1 * cCur - cPrev;
        cPrev = cCur;
        cCur = cNext;
      }
      coefficients[j] += value * cosines;
    }
  }
  for (int j = 0; j < COEFFICIENTS / 4; ++j) coefficients[j] *= 2.0 / float(lightSteps);
  return tau;
}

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
  if (!(kout > kin)) {
    for (int j = 0; j < LAYERS_PER_FACE; ++j) imageStore(mapImage, ivec3(texel.xy, base + j), vec4(0.0));
    return;
  }

  vec3 ov = (voxelFromLocal * vec4(o, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * d;

  // 1. Find Kstart, where the medium starts, Kcut, where tau reaches the cut (or Kout), and
  // where tau crosses the warp's levels on the way.
  float dt = (kout - kin) / float(lightSteps);
  float cut = cutAtTau == 1 ? TAU_CUT : 3.0e38;
  float tau = 0.0, kstart = kout, kcut = kout, sigmaCut = 0.0;
  vec3 crossings = vec3(-1.0);  // depths where T falls to 3/4, 1/2, 1/4; -1 until reached
  for (int m = 0; m < lightSteps; ++m) {
    float dtau = sigmaAtVoxel(ov + (kin + (float(m) + 0.5) * dt) * dv) * dt;
    if (dtau > 0.0 && kstart == kout) kstart = kin + max(float(m) - 0.5, 0.0) * dt;
    if (tau + dtau < cut) noteCrossings(tau, dtau, kin + float(m) * dt, dt, crossings);
    else {
      // Locate the cut within this step on a finer grid: dense media pass TAU_CUT in a
      // fraction of a step, and the extinction there continues tau beyond Kcut.
      const int SUBSTEPS = 16;
      float subDt = dt / float(SUBSTEPS);
      float subStart = kin + float(m) * dt;
      for (int n = 0; n < SUBSTEPS; ++n) {
        float sigma = sigmaAtVoxel(ov + (subStart + (float(n) + 0.5) * subDt) * dv);
        noteCrossings(tau, sigma * subDt, subStart + float(n) * subDt, subDt, crossings);
        if (sigma > 0.0 && tau + sigma * subDt >= cut) {
          kcut = subStart + (float(n) + (cut - tau) / (sigma * subDt)) * subDt;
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

  // 2. Fit the series. A stiff ray (T falls below 1/4 before Kcut) whose plain series lets T
  // rise by more than the tolerance is fitted again in the warped coordinate; a soft ray keeps
  // the plain series: its tau is smooth, and the knots' kinks would cost it more than they gain.
  kin = min(kstart, kcut);
  float length01 = kcut - kin;
  vec3 knots = vec3(0.25, 0.5, 0.75);
  tau = project(ov, dv, kin, length01, knots, coefficients);
  if (warp == 1 && crossings.z >= 0.0 && crossings.z < kcut && length01 > 0.0 &&
      largestRise(coefficients, tau) > monotoneTolerance) {
    knots = clamp((crossings - kin) / length01, 0.0, 1.0);
    knots.y = max(knots.y, knots.x);
    knots.z = max(knots.z, knots.y);
    tau = project(ov, dv, kin, length01, knots, coefficients);
  }

  // 3. Windowing. Adaptive: the weakest of b = 0, 1, 2, ..., 32 whose transmittance does not
  // rise along the ray by more than the tolerance (b = 32 is in effect the heat kernel, a
  // positive unimodal smoothing, so it keeps a non-increasing T non-increasing).
  if (windowMode != 0) {
    vec4 windowed[COEFFICIENTS / 4];
    for (int attempt = 0; attempt < 7; ++attempt) {
      float b = windowMode == 1 ? 0.0 : (attempt == 0 ? 0.0 : exp2(float(attempt - 1)));
      for (int j = 0; j < COEFFICIENTS / 4; ++j)
        for (int k = 0; k < 4; ++k) windowed[j][k] = coefficients[j][k] * windowWeight(4 * j + k, b);
      if (windowMode == 1 || largestRise(windowed, tau) <= monotoneTolerance) break;
    }
    coefficients = windowed;
  }
  imageStore(mapImage, ivec3(texel.xy, base), vec4(kin, kcut, tau, sigmaCut));
  imageStore(mapImage, ivec3(texel.xy, base + 1), vec4(knots, 0.0));
  for (int j = 0; j < COEFFICIENTS / 4; ++j) imageStore(mapImage, ivec3(texel.xy, base + 2 + j), coefficients[j]);
}
