// The slices map (MapKind::Slices): per texel, the absorbed fraction g(tau) = tau / (1 + tau)
// (shaders/levels.glsl) at SLICES depths from Kstart (where the medium starts, g = 0) to Kend
// (where it ends, or where tau reaches TAU_CUT; g = G there), in a 3D texture of 16-bit
// slices, so that one trilinear fetch blends four texels and two slices at once. The slices
// lie at equal steps of u, a piecewise-linear warp of depth through WARP_SEGMENTS + 1 knots
// K_0 = Kstart < K_1 < ... < K_W = Kend, K_i where tau / (1.5 + tau) reaches i / W of its
// value at Kend (warpKnotTau), at u = knotSlice(i) / (SLICES - 1): every segment holds an
// equal share of that measure of the absorbed light and as many slices as the others, within
// one, so steep parts of the ray get as many slices as soft ones,
// and blending neighbours at equal u moves a front sideways instead of smearing it. The knots
// (depths over [0, the light's depth range]) are a 2D array beside it, four a layer,
// KNOT_LAYERS a face. T never rises along a ray: each texel's slices grow with u, and so does
// their blend.
#ifdef SLICES
const int KNOT_LAYERS = (WARP_SEGMENTS + 1) / 4;

// Where knot i sits among the slices, in slice steps: at its equal share i (S - 1) / W, but
// the last inner knot half a step past the slice below its share, midway between two slices.
// A ray that leaves the medium short of TAU_CUT gains most of its last segment's share just
// past K_(W-1), then a thin tail; a slice on or next to that knot would read the rise on one
// side only and leak light (docs/RENDERING.md, "Slices"). The other knots stay at their
// shares, where slices near them measured better in soft media.
float knotSlice(int i) {
  if (i == WARP_SEGMENTS - 1) return float(i * (SLICES - 1) / WARP_SEGMENTS) + 0.5;
  return float(min(i, WARP_SEGMENTS) * (SLICES - 1)) / float(WARP_SEGMENTS);
}

// The optical depth at warp knot j of a ray whose tau reaches tauLast at Kend: where
// tau / (1.5 + tau) reaches j / WARP_SEGMENTS of its value there. Shares of g = tau / (1 + tau),
// as until the twentieth session, left the last segment tau 3.2 to 8 at the cut, too coarse
// where a dense medium is seen lit from inside it (random seed 20024 on axes: a spot inside the
// cloud at density scale 3.8, afm 1.0% at `final`, then 0.15% at 1.25). 1.5 (twenty-sixth
// session) moves that knot to tau 3.9: a camera inside a dense cloud under a sun, which sees
// that stretch close up, measured 1.45% at `preview` with 1.25 and 0.29% with 1.5, while the
// presets sweep moved 0.04 of a point at most (docs/RENDERING.md, "The knots' shares").
float warpKnotTau(int j, float tauLast) {
  const float a = 1.5;
  float share = float(j) / float(WARP_SEGMENTS) * tauLast / (a + tauLast);
  return a * share / (1.0 - share);
}

// Where the slices texture holds position u in [0, 1] of the slices of (uv, face).
vec3 sliceCoord(sampler3D slices, vec3 uvFace, float u) {
  return vec3(uvFace.xy, (uvFace.z * float(SLICES) + 0.5 + u * float(SLICES - 1)) / float(textureSize(slices, 0).z));
}

// Optical depth at depth s (world units along the texel's ray) from the slices map at (uv,
// face), its knots read from `knotMap`. Past Kend it is tau there, and `tail` says how a cut ray
// goes on (levels.glsl, MapTail).
float slicesLookup(sampler3D slices, sampler2DArray knotMap, vec3 uvFace, float s, float depthRange, out vec3 tail) {
  float x = s / depthRange, layer = float(KNOT_LAYERS) * uvFace.z;
  tail = vec3(0.0);
  vec4 knots = textureLod(knotMap, vec3(uvFace.xy, layer), 0.0);  // K_0 .. K_3
  if (x <= knots.x) return 0.0;
  // u = the sum over segments [K_i, K_i+1] of the share of it below x times its width in u.
  float u = 0.0;
  for (int l = 0; l < KNOT_LAYERS; ++l) {
    vec4 next = l + 1 < KNOT_LAYERS ? textureLod(knotMap, vec3(uvFace.xy, layer + float(l + 1)), 0.0) : vec4(2.0);
    vec4 share = clamp((x - knots) / max(vec4(knots.yzw, next.x) - knots, vec4(1e-7)), 0.0, 1.0);
    int i = 4 * l;  // K_W starts no segment: its width is 0
    vec4 width = vec4(knotSlice(i + 1), knotSlice(i + 2), knotSlice(i + 3), knotSlice(i + 4)) -
                 vec4(knotSlice(i), knotSlice(i + 1), knotSlice(i + 2), knotSlice(i + 3));
    u += dot(share, width);
    if (l + 1 < KNOT_LAYERS) knots = next;
  }
  u /= float(SLICES - 1);
  float g = min(textureLod(slices, sliceCoord(slices, uvFace, u), 0.0).r, 0.99), tau = tauOfLevel(g);
  if (u >= 1.0) {
    float tauBefore = warpKnotTau(WARP_SEGMENTS - 1, tau);
    tail = vec3(cutShare(tau), (x - knots.w) * depthRange, (tau - tauBefore) / max((knots.w - knots.z) * depthRange, 1e-30));
  }
  return tau;
}
#endif
