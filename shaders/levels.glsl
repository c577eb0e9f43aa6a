// The levels map (MapKind::Levels): per texel, where along its light ray the transmittance T
// crosses N = CHANNELS - 2 fixed fractions of the way from 1 down to T_last, the ray's
// transmittance past the medium (floored at e^-TAU_CUT):
//   T_j = 1 - (j / N) A,  A = 1 - T_last,  j = 0 .. N,
// knot 0 at Kstart (where the medium starts), knot N at Kend (where it ends, or where T
// reaches the floor). Before Kstart T = 1; between knots a monotone cubic in tau; past Kend T_last,
// or, where the ray was cut at TAU_CUT, tau going on at the last segment's slope. T never
// rises along a ray: knots are sorted and the cubic is monotone.
// Channels, four a layer, all unorm16 (depths over [0, the light's depth range]):
//   Kstart, Kend, A, depth of knot 1, ..., depth of knot N - 1.
#ifdef CHANNELS
const int LEVEL_LAYERS = CHANNELS / 4;
const int LEVELS = CHANNELS - 2;

// Optical depth at knot j of a map with absorbed fraction A: -ln T_j.
float knotTau(int j, float absorbed) {
  return -log(1.0 - float(j) / float(LEVELS) * absorbed);
}

// Fritsch-Butland slope at a knot from the secant slopes either side: their harmonic mean,
// which keeps the cubic monotone (0 where either side is flat).
float knotSlope(float left, float right) {
  return left > 0.0 && right > 0.0 ? 2.0 * left * right / (left + right) : 0.0;
}

// Optical depth at normalized depth x from one texel's channels, or from a blend of several:
// T_j is linear in A, so blending channels blends knots, (depth, T) pairs, index by index.
// The cubic runs in tau: constant extinction makes tau linear, while T spans a factor of
// hundreds over a dense ray's last segment, where a cubic in T would be far off.
float levelsOpticalDepth(vec4 layers[LEVEL_LAYERS], float x) {
  vec4 head = layers[0];  // Kstart, Kend, A, knot 1
  float absorbed = head.z;
  if (x <= head.x || absorbed <= 0.0) return 0.0;
  if (x >= head.y) {
    // Past Kend. A cut ray goes on at its last segment's slope (a view step across a dense
    // skin weighs its light by the tau it reaches at its end); A is 16-bit, so tau(A) is
    // only good to +-0.05 at the cut, hence the ramp.
    float tauEnd = -log(1.0 - absorbed);
    float cut = clamp((tauEnd - (TAU_CUT - 1.0)) / 0.5, 0.0, 1.0);
    if (cut == 0.0) return tauEnd;
    float lastKnot = layers[LEVEL_LAYERS - 1].w;
    float slope = (tauEnd - knotTau(LEVELS - 1, absorbed)) / max(head.y - lastKnot, 1e-7);
    return tauEnd + cut * slope * (x - head.y);
  }
  // Knots n - 1, n, n + 1, n + 2 around x (knot n <= x < knot n + 1); a missing outer
  // neighbour (-1) makes that end's slope the secant's.
  float before = -1.0, lo = head.x, hi = head.y, after = -1.0;
  int n = 0, above = 0;
  for (int l = 0; l < LEVEL_LAYERS; ++l)
    for (int k = l == 0 ? 3 : 0; k < 4; ++k) {
      float knot = layers[l][k];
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
  if (above == 1) after = head.y;  // knot N, Kend, follows the last inner knot
  const float TINY = 1e-7;
  float tauLo = knotTau(n, absorbed), tauHi = knotTau(n + 1, absorbed);
  float h = max(hi - lo, TINY);
  float secant = (tauHi - tauLo) / h;
  float slopeLo = before >= 0.0 ? knotSlope((tauLo - knotTau(n - 1, absorbed)) / max(lo - before, TINY), secant) : secant;
  float slopeHi = above >= 1 ? knotSlope(secant, (knotTau(n + 2, absorbed) - tauHi) / max(after - hi, TINY)) : secant;
  float t = clamp((x - lo) / h, 0.0, 1.0);
  float t2 = t * t, t3 = t2 * t;
  return (2.0 * t3 - 3.0 * t2 + 1.0) * tauLo + (t3 - 2.0 * t2 + t) * h * slopeLo + (-2.0 * t3 + 3.0 * t2) * tauHi +
         (t3 - t2) * h * slopeHi;
}

// Optical depth at depth s (world units along the texel's ray) from a levels map at (uv,
// face): the face's channels blended bilinearly by the hardware. Before the medium one fetch
// decides; past it, the first and last layers.
float levelsLookup(sampler2DArray map, vec3 uvFace, float s, float depthRange) {
  float layer = uvFace.z * float(LEVEL_LAYERS), x = s / depthRange;
  vec4 layers[LEVEL_LAYERS];
  layers[0] = textureLod(map, vec3(uvFace.xy, layer), 0.0);
  if (x <= layers[0].x || layers[0].z <= 0.0) return 0.0;
  if (x >= layers[0].y) {
    layers[LEVEL_LAYERS - 1] = textureLod(map, vec3(uvFace.xy, layer + float(LEVEL_LAYERS - 1)), 0.0);
  } else {
    for (int l = 1; l < LEVEL_LAYERS; ++l) layers[l] = textureLod(map, vec3(uvFace.xy, layer + float(l)), 0.0);
  }
  return levelsOpticalDepth(layers, x);
}
#endif
