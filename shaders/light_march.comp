// AFM light pass for the levels map (shaders/levels.glsl, CHANNELS) and the slices map
// (shaders/slices.glsl, SLICES): per texel, march the light ray through the medium box, find
// where the medium starts and ends and the optical depth it reaches (pass 0), then march again
// over the same samples recording what the map keeps: the levels' knots (pass 1); the slices'
// warp knots (pass 1), then their slices (pass 2). Extinction is taken constant over each light
// step (its midpoint value; stiff steps are split), so tau is linear within a step and what is
// recorded is exact under that assumption. A second dispatch (fillPass) gives texels whose ray
// misses the medium the mean depths of their non-empty neighbours: their T is 1 either way,
// but bilinear blending at the medium's silhouette then moves depths sideways instead of
// toward an arbitrary depth.
#include "common.glsl"
#include "levels.glsl"
#include "slices.glsl"

layout(local_size_x = 8, local_size_y = 8) in;

uniform int lightIndex;
uniform int lightSteps;
uniform int fillPass;

ivec3 texel;
float kstart = -1.0, kend = 0.0, lastLevel = 0.0;  // pass 0's findings (depths in world units)
int j = 1;                                         // the next knot or slice to record
float nextTau = 0.0;                               // levels and warp knots: the next knot's tau

#ifdef SLICES
layout(rgba32f, binding = 0) uniform image2DArray knotImage;  // KNOT_LAYERS a face (slices.glsl)
layout(r16, binding = 1) uniform image3D sliceImage;  // read by the fill pass
const int PASSES = 3;
float warp[WARP_SEGMENTS + 1];  // knot depths, Kstart first and Kend last
float nextSliceDepth;           // pass 2: the depth of slice j

// Whether the ray of texel (q, this face) meets the medium: its last slice, G, is above 0.
bool lit(ivec2 q) {
  return imageLoad(sliceImage, ivec3(q, texel.z * SLICES + SLICES - 1)).r > 0.0;
}

// Slice k holds g(tau), never above G (float rounding near Kend must not let T rise there).
void storeSlice(int k, float tau) {
  imageStore(sliceImage, ivec3(texel.xy, texel.z * SLICES + k), vec4(min(levelOf(tau), lastLevel)));
}

// The depth of slice k: equal steps of u, through the warp. Its segment is the last i whose
// knot lies at or below it (slices.glsl, knotSlice): i (S - 1) <= k W, but K_(W-1) half a step
// past the slice below its share.
float sliceDepth(int k) {
  int segment = min(k * WARP_SEGMENTS / (SLICES - 1), WARP_SEGMENTS - 1);
  if (float(k) < knotSlice(segment)) segment -= 1;
  float start = knotSlice(segment);
  return mix(warp[segment], warp[segment + 1], (float(k) - start) / (knotSlice(segment + 1) - start));
}

// Pass 1: where tau reaches the warp knots' levels; pass 2: tau at each slice. tau is linear
// within the substep [start, start + subDt] (and flat over the empty ones skipped before it:
// the clamp). Returns true when nothing is left to record.
bool record(int pass, float start, float subDt, float tauBefore, float dtau) {
  float end = start + subDt;
  if (pass == 1) {
    if (tauBefore + dtau >= nextTau)
      for (; j < WARP_SEGMENTS && tauBefore + dtau >= nextTau; nextTau = warpKnotTau(++j, tauOfLevel(lastLevel)))
        warp[j] = start + (nextTau - tauBefore) / dtau * subDt;
    return j >= WARP_SEGMENTS;
  }
  if (nextSliceDepth <= end)
    for (; j < SLICES - 1 && nextSliceDepth <= end; nextSliceDepth = sliceDepth(++j))
      storeSlice(j, tauBefore + dtau * clamp((nextSliceDepth - start) / subDt, 0.0, 1.0));
  return j >= SLICES - 1;
}

// After pass `pass` (>= 1): what the next pass starts from.
void finishPass(int pass) {
  if (pass == 1) {
    for (; j < WARP_SEGMENTS; ++j) warp[j] = kend;  // knots the sums miss by rounding
    j = 1;
    nextSliceDepth = sliceDepth(1);
    storeSlice(0, 0.0);
  }
}

void storeTexel() {
  float scale = 1.0 / lights[lightIndex].map.w;
  bool lit = lastLevel > 0.0;
  for (int l = 0; l < KNOT_LAYERS; ++l) {
    vec4 knots = vec4(warp[4 * l], warp[4 * l + 1], warp[4 * l + 2], warp[4 * l + 3]) * scale;
    imageStore(knotImage, ivec3(texel.xy, KNOT_LAYERS * texel.z + l), lit ? knots : vec4(0.0));
  }
  // The slices the march did not reach (all of them when the ray missed the medium): G.
  if (!lit) j = 0;
  for (; j < SLICES; ++j) storeSlice(j, 1e30);
}

void fillEmpty(int size) {
  int base = KNOT_LAYERS * texel.z;
  if (lit(texel.xy)) return;
  vec4 sums[KNOT_LAYERS];
  for (int l = 0; l < KNOT_LAYERS; ++l) sums[l] = vec4(0.0);
  float found = 0.0;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 q = texel.xy + ivec2(dx, dy);
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ivec2(size)))) continue;
      if (!lit(q)) continue;
      found += 1.0;
      for (int l = 0; l < KNOT_LAYERS; ++l) sums[l] += imageLoad(knotImage, ivec3(q, base + l));
    }
  if (found == 0.0) return;
  // Still no attenuation (every slice 0): only the neighbours' knots are borrowed.
  for (int l = 0; l < KNOT_LAYERS; ++l) imageStore(knotImage, ivec3(texel.xy, base + l), sums[l] / found);
}

#else
layout(rgba16, binding = 0) uniform image2DArray mapImage;
const int PASSES = 2;
float channels[CHANNELS];  // Kstart, Kend, G, knots 1 .. N - 1, normalized depths

// Pass 1: the depth of each knot j = 1 .. N - 1, where tau reaches knotTau(j, G).
bool record(int pass, float start, float subDt, float tauBefore, float dtau) {
  if (tauBefore + dtau >= nextTau)
    for (; j < LEVELS && tauBefore + dtau >= nextTau; nextTau = knotTau(++j, lastLevel))
      channels[j + 2] = (start + (nextTau - tauBefore) / dtau * subDt) / lights[lightIndex].map.w;
  return j >= LEVELS;
}

void finishPass(int pass) {}

void storeChannels(int base) {
  for (int l = 0; l < LEVEL_LAYERS; ++l)
    imageStore(mapImage, ivec3(texel.xy, base + l),
               clamp(vec4(channels[4 * l], channels[4 * l + 1], channels[4 * l + 2], channels[4 * l + 3]), 0.0, 1.0));
}

void storeTexel() {
  if (!(lastLevel > 0.0))
    for (int c = 0; c < CHANNELS; ++c) channels[c] = 0.0;
  storeChannels(texel.z * LEVEL_LAYERS);
}

void fillEmpty(int size) {
  int base = texel.z * LEVEL_LAYERS;
  if (imageLoad(mapImage, ivec3(texel.xy, base)).z > 0.0) return;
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
  storeChannels(base);
}
#endif

void main() {
  LightData L = lights[lightIndex];
  texel = ivec3(gl_GlobalInvocationID);
  int size = int(L.map.y);
  if (texel.x >= size || texel.y >= size) return;
  if (fillPass == 1) {
    fillEmpty(size);
    return;
  }

  vec3 o, d;
  texelRay(L, texel, o, d);
  vec2 box = boxInterval(o, d);
  // Perspective rays start at the light; ortho rays at the near plane (all of the box is ahead).
  float kin = L.params.z == 0.0 ? box.x : max(box.x, 0.0);
  float kout = box.y;
  if (!(kout > kin)) {
    storeTexel();
    return;
  }
  vec3 ov = (voxelFromLocal * vec4(o, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * d;
  float dt = (kout - kin) / float(lightSteps);

  // A step whose optical depth could exceed STIFF_STEP is marched in SUBSTEPS parts, so a
  // medium that extinguishes the light within a step still gets its knots where they are.
  const float STIFF_STEP = 0.25;
  const int SUBSTEPS = 16;
  kend = kin;
  // Passes after the first start at the step holding Kstart, in the state the first pass had
  // there, so they march the same substeps without the empty stretch before the medium.
  // llvmpipe ends an invocation's loops after 65535 iterations in all: one loop iteration per
  // substep, record's loops entered only when they record, and at most this many extra
  // substeps a pass keep every pass within it at 4096 light steps (a loop over steps with an
  // inner loop over substeps did not: docs/RENDERING.md, "Chunked dispatches").
  int firstStep = 0, budgetAtFirst = 4096 / PASSES;
  float blockAtFirst = blockMaxSigma(ov + kin * dv);
  for (int pass = 0; pass < PASSES; ++pass) {
    float tauBefore = 0.0;
    bool done = false;
    int substepBudget = budgetAtFirst;
    float blockAtStart = blockAtFirst, coarse = 0.0, subDt = dt;
    int parts = 1;
    for (int m = firstStep, n = 0; m < lightSteps && !done; n = n + 1 == parts ? 0 : n + 1, m += n == 0 ? 1 : 0) {
      if (n == 0) {
        // A step starting in an empty block: on to the step holding the block's exit (the
        // steps before it sample nothing).
        if (blockAtStart == 0.0) {
          int exitStep = int((blockExit(ov, dv, ov + (kin + float(m) * dt) * dv) - kin) / dt);
          if (exitStep > m) {
            m = exitStep - 1;
            parts = 1;
            continue;
          }
        }
        if (kstart < 0.0) {  // first pass, before the medium: where the later passes start
          firstStep = m;
          budgetAtFirst = substepBudget;
          blockAtFirst = blockAtStart;
        }
        coarse = sigmaAtVoxel(ov + (kin + (float(m) + 0.5) * dt) * dv) * dt;
        // Stiff: the blocks at either end of the step could extinguish the light within it
        // (the midpoint alone can miss a dense front in the step's far half).
        float blockAtEnd = blockMaxSigma(ov + (kin + float(m + 1) * dt) * dv);
        parts = substepBudget > 0 ? clamp(int(ceil(max(blockAtStart, blockAtEnd) * dt / STIFF_STEP)), 1, SUBSTEPS) : 1;
        blockAtStart = blockAtEnd;
        substepBudget -= parts - 1;
        subDt = dt / float(parts);
      }
      float start = kin + float(m) * dt + float(n) * subDt;
      float dtau = parts == 1 ? coarse : sigmaAtVoxel(ov + (start + 0.5 * subDt) * dv) * subDt;
      if (!(dtau > 0.0)) continue;
      float tauAfter = tauBefore + dtau;
      if (pass == 0) {
        if (kstart < 0.0) kstart = start;
        done = tauAfter >= TAU_CUT;
        kend = done ? start + (TAU_CUT - tauBefore) / dtau * subDt : start + subDt;
      } else {
        done = record(pass, start, subDt, tauBefore, dtau);
      }
      tauBefore = min(tauAfter, TAU_CUT);
    }
    if (pass == 0) {
      lastLevel = levelOf(tauBefore);
      if (kstart < 0.0 || !(lastLevel > 0.0)) break;
#ifdef SLICES
      warp[0] = kstart;
      warp[WARP_SEGMENTS] = kend;
      nextTau = warpKnotTau(1, tauOfLevel(lastLevel));
#else
      channels[0] = kstart / L.map.w;
      channels[1] = kend / L.map.w;
      channels[2] = lastLevel;
      for (int c = 3; c < CHANNELS; ++c) channels[c] = channels[1];  // knots the sums miss by rounding
      nextTau = knotTau(1, lastLevel);
#endif
    } else {
      finishPass(pass);
    }
  }
  storeTexel();
}
