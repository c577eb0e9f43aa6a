// The levels map (MapKind::Levels): per texel, where along its light ray the transmittance T
// crosses N = CHANNELS - 2 fixed fractions of the way from 1 down to T_last, the ray's
// transmittance past the medium (floored at e^-TAU_CUT):
//   T_j = 1 - (j / N) A,  A = 1 - T_last,  j = 0 .. N,
// knot 0 at Kstart (where the medium starts), knot N at Kend (where it ends, or where T
// reaches the floor). Optical depth is linear between knots (constant extinction between
// them), so T never rises along a ray, and before Kstart T = 1, past Kend T = T_last.
// Channels, four a layer, all unorm16 (depths over [0, the light's depth range]):
//   Kstart, Kend, A, depth of knot 1, ..., depth of knot N - 1.
// Because T_j is linear in A, blending the channels of neighbouring texels (hardware bilinear
// filtering) blends their knots, (depth, T) pairs, index by index: the camera pass reads one
// filtered set of channels per lookup instead of reconstructing four texels.
#ifdef CHANNELS
const int LEVEL_LAYERS = CHANNELS / 4;
const int LEVELS = CHANNELS - 2;
const float TAU_MAX_LOOKUP = 80.0;  // e^-80 is 0 for any output

// Optical depth at knot j of a map with absorbed fraction A: -ln T_j.
float knotTau(int j, float absorbed) {
  return -log(1.0 - float(j) / float(LEVELS) * absorbed);
}

// Fritsch-Butland slope at a knot from the secant slopes either side: their harmonic mean,
// which keeps the cubic monotone (0 where either side is flat).
float knotSlope(float left, float right) {
  return left > 0.0 && right > 0.0 ? 2.0 * left * right / (left + right) : 0.0;
}

// Optical depth at depth s (world units along the texel's ray) from a levels map at (uv,
// face), the face's channels blended bilinearly. depthRange: the unorm16 depths' scale.
// Between knots, a monotone cubic through them (Hermite, Fritsch-Butland slopes from the
// neighbouring knots): the light's optical depth is smooth along most rays, and the cubic
// takes its curvature that a straight line between knots would miss.
float levelsOpticalDepth(sampler2DArray map, vec3 uvFace, float s, float depthRange) {
  float layer = uvFace.z * float(LEVEL_LAYERS);
  vec4 head = textureLod(map, vec3(uvFace.xy, layer), 0.0);  // Kstart, Kend, A, knot 1
  float x = s / depthRange, absorbed = head.z;
  if (x <= head.x || absorbed <= 0.0) return 0.0;
  if (x >= head.y) {
    // Past Kend: T_last where the medium ended; where the ray was cut at TAU_CUT, tau goes on
    // at the last segment's slope, as the medium's extinction would take it on (a view step
    // across a dense skin weighs its light by the tau it reaches at its end).
    float tauEnd = -log(1.0 - absorbed);
    float cut = clamp((tauEnd - (TAU_CUT - 1.0)) / 0.5, 0.0, 1.0);  // A is 16-bit: tau(A) is +-0.05 at the cut
    if (cut == 0.0) return tauEnd;
    float lastKnot = textureLod(map, vec3(uvFace.xy, layer + float(LEVEL_LAYERS - 1)), 0.0).w;
    float slope = (tauEnd - knotTau(LEVELS - 1, absorbed)) / max(head.y - lastKnot, 1e-7);
    return min(tauEnd + cut * slope * (x - head.y), TAU_MAX_LOOKUP);
  }
  // Knots n - 1, n, n + 1, n + 2 around x (knot n <= x < knot n + 1); knots are sorted,
  // blended or not. A missing outer neighbour (-1) makes that end's slope the secant's.
  float before = -1.0, lo = head.x, hi = head.y, after = -1.0;
  int n = 0, above = 0;
  for (int l = 0; l < LEVEL_LAYERS; ++l) {
    vec4 depths = l == 0 ? vec4(head.w) : textureLod(map, vec3(uvFace.xy, layer + float(l)), 0.0);
    for (int k = l == 0 ? 3 : 0; k < 4; ++k) {
      float knot = depths[k];
      if (knot <= x) {
        before = lo;
        lo = knot;
        n = 4 * l + k - 2;
      } else {
        if (above == 0) hi = knot;
        else if (above == 1) after = knot;
        ++above;
      }
    }
  }
  if (above == 0) hi = head.y;  // x lies past the last inner knot: the segment ends at Kend
  else if (above == 1) after = head.y;
  if (n == LEVELS - 1) after = -1.0;
  const float TINY = 1e-7;
  float tauLo = knotTau(n, absorbed), tauHi = knotTau(n + 1, absorbed);
  float h = max(hi - lo, TINY);
  float secant = (tauHi - tauLo) / h;
  float slopeLo = before >= 0.0 ? knotSlope((tauLo - knotTau(n - 1, absorbed)) / max(lo - before, TINY), secant) : secant;
  float slopeHi = after >= 0.0 ? knotSlope(secant, (knotTau(n + 2, absorbed) - tauHi) / max(after - hi, TINY)) : secant;
  float t = clamp((x - lo) / h, 0.0, 1.0);
  float t2 = t * t, t3 = t2 * t;
  return (2.0 * t3 - 3.0 * t2 + 1.0) * tauLo + (t3 - 2.0 * t2 + t) * h * slopeLo +
         (-2.0 * t3 + 3.0 * t2) * tauHi + (t3 - t2) * h * slopeHi;
}
#endif
