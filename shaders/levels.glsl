// The levels map (MapKind::Levels): per texel, where along its light ray the optical depth tau
// crosses N = CHANNELS - 2 fixed fractions of the way up to tau_last, the ray's optical depth
// past the medium (capped at TAU_CUT), the fractions taken of g(tau) = tau / (1 + tau):
//   g_j = (j / N) G,  G = g(tau_last),  tau_j = g_j / (1 - g_j),  j = 0 .. N,
// knot 0 at Kstart (where the medium starts), knot N at Kend (where it ends, or where tau
// reaches the cap). g is 1 - T to first order, so knots are as dense as T-levels where the light
// is bright, yet they reach further into the dark tail, and tau_j needs no logarithm: one
// division (the lookup's cost on llvmpipe is its arithmetic, not its fetches). Before Kstart
// tau = 0; between knots a monotone cubic in tau; past Kend tau_last, and where the ray was cut
// the camera pass's refining pass marches the rest (cutShare). T never rises along a ray: knots are sorted and
// the cubic is monotone.
// Channels, four a layer, all unorm16 (depths over [0, the light's depth range]):
//   Kstart, Kend, G, depth of knot 1, ..., depth of knot N - 1.
// g(tau) = tau / (1 + tau) and its inverse.
float levelOf(float tau) {
  return tau / (1.0 + tau);
}
float tauOfLevel(float g) {
  return g / (1.0 - g);
}

// Past Kend a lookup of the levels or slices map reads tau at Kend, and a tail = (cutShare, the
// depth past Kend, the last segment's slope) says how the ray goes on: cutShare is how much of
// the optical depth past Kend it still gathers, from tau at Kend: all of it where the ray was
// cut at TAU_CUT, none where it left the medium there, the ramp keeping a blend of cut and
// uncut neighbours continuous. The camera pass takes tau on at the slope (a view step across
// a dense skin weighs its light by the tau it reaches at its end), and its refining pass
// marches the rest instead (camera.comp, addTails).
float cutShare(float tauEnd) {
  return clamp((tauEnd - (TAU_CUT - 1.0)) / 0.5, 0.0, 1.0);
}

#ifdef CHANNELS
const int LEVEL_LAYERS = CHANNELS / 4;
const int LEVELS = CHANNELS - 2;

// Optical depth at knot j of a map whose last level is G.
float knotTau(int j, float lastLevel) {
  return tauOfLevel(float(j) / float(LEVELS) * lastLevel);
}

// Fritsch-Butland slope at a knot from the secant slopes either side: their harmonic mean,
// which keeps the cubic monotone (0 where either side is flat).
float knotSlope(float left, float right) {
  return left > 0.0 && right > 0.0 ? 2.0 * left * right / (left + right) : 0.0;
}

// Optical depth at normalized depth x (before Kend) from one texel's channels, or from a blend
// of several: g_j is linear in G, so blending channels blends knots, (depth, g) pairs, index by
// index. The cubic runs in tau: constant extinction makes tau linear, while T spans a factor of
// hundreds over a dense ray's last segment, where a cubic in T would be far off.
float levelsOpticalDepth(vec4 layers[LEVEL_LAYERS], float x) {
  vec4 head = layers[0];  // Kstart, Kend, G, knot 1
  float lastLevel = head.z;
  if (x <= head.x || lastLevel <= 0.0) return 0.0;
  // Knots n - 1, n, n + 1, n + 2 around x (knot n <= x < knot n + 1), found with vector
  // compares only (a loop indexing the channels one by one costs llvmpipe more than the rest of
  // the lookup); a missing outer neighbour (-1) makes that end's slope the secant's. Knots at
  // equal depths count once as neighbours: the slopes stay within the monotone range.
  const vec4 NONE = vec4(2.0);  // above every depth: Kstart, Kend and G are not inner knots
  float lo = head.x, hi = head.y;
  int n = 0;
  for (int l = 0; l < LEVEL_LAYERS; ++l) {
    vec4 knots = l == 0 ? vec4(NONE.xyz, head.w) : layers[l];
    bvec4 below = lessThanEqual(knots, vec4(x));
    n += int(dot(vec4(below), vec4(1.0)));
    vec4 under = mix(vec4(-1.0), knots, below), over = mix(knots, NONE, below);
    lo = max(lo, max(max(under.x, under.y), max(under.z, under.w)));
    hi = min(hi, min(min(over.x, over.y), min(over.z, over.w)));
  }
  float before = n > 0 ? head.x : -1.0, after = hi < head.y ? head.y : -1.0;
  for (int l = 0; l < LEVEL_LAYERS; ++l) {
    vec4 knots = l == 0 ? vec4(NONE.xyz, head.w) : layers[l];
    vec4 under = mix(vec4(-1.0), knots, lessThan(knots, vec4(lo)));
    vec4 over = mix(NONE, knots, greaterThan(knots, vec4(hi)));
    before = max(before, max(max(under.x, under.y), max(under.z, under.w)));
    after = min(after < 0.0 ? 2.0 : after, min(min(over.x, over.y), min(over.z, over.w)));
  }
  if (after > 1.5) after = -1.0;
  const float TINY = 1e-7;
  float tauLo = knotTau(n, lastLevel), tauHi = knotTau(n + 1, lastLevel);
  float h = max(hi - lo, TINY);
  float secant = (tauHi - tauLo) / h;
  float slopeLo = before >= 0.0 ? knotSlope((tauLo - knotTau(n - 1, lastLevel)) / max(lo - before, TINY), secant) : secant;
  float slopeHi = after >= 0.0 ? knotSlope(secant, (knotTau(n + 2, lastLevel) - tauHi) / max(after - hi, TINY)) : secant;
  float t = clamp((x - lo) / h, 0.0, 1.0);
  float t2 = t * t, t3 = t2 * t;
  return (2.0 * t3 - 3.0 * t2 + 1.0) * tauLo + (t3 - 2.0 * t2 + t) * h * slopeLo + (-2.0 * t3 + 3.0 * t2) * tauHi +
         (t3 - t2) * h * slopeHi;
}

// Optical depth at depth s (world units along the texel's ray) from a levels map at (uv,
// face): the face's channels blended bilinearly by the hardware. Before the medium one fetch
// decides; past it, the first and last layers.
float levelsLookup(sampler2DArray map, vec3 uvFace, float s, float depthRange, out vec3 tail) {
  float layer = uvFace.z * float(LEVEL_LAYERS), x = s / depthRange;
  vec4 layers[LEVEL_LAYERS];
  layers[0] = textureLod(map, vec3(uvFace.xy, layer), 0.0);
  tail = vec3(0.0);
  if (x <= layers[0].x || layers[0].z <= 0.0) return 0.0;
  if (x >= layers[0].y) {
    float lastLevel = layers[0].z, tauEnd = tauOfLevel(lastLevel);
    float lastKnot = textureLod(map, vec3(uvFace.xy, layer + float(LEVEL_LAYERS - 1)), 0.0).w;
    float slope = (tauEnd - knotTau(LEVELS - 1, lastLevel)) / max((layers[0].y - lastKnot) * depthRange, 1e-30);
    tail = vec3(cutShare(tauEnd), (x - layers[0].y) * depthRange, slope);
    return tauEnd;
  }
  for (int l = 1; l < LEVEL_LAYERS; ++l) layers[l] = textureLod(map, vec3(uvFace.xy, layer + float(l)), 0.0);
  return levelsOpticalDepth(layers, x);
}
#endif
