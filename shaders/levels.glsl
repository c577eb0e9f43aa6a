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

// Optical depth at depth s (world units along the texel's ray) from a levels map at (uv,
// face), the face's channels blended bilinearly. depthRange: the unorm16 depths' scale.
float levelsOpticalDepth(sampler2DArray map, vec3 uvFace, float s, float depthRange) {
  float layer = uvFace.z * float(LEVEL_LAYERS);
  vec4 head = textureLod(map, vec3(uvFace.xy, layer), 0.0);  // Kstart, Kend, A, knot 1
  float x = s / depthRange, absorbed = head.z;
  if (x <= head.x || absorbed <= 0.0) return 0.0;
  if (x >= head.y) return -log(1.0 - absorbed);
  // The knot interval [lo, hi] holding x: knots are sorted, blended or not.
  float lo = head.x, hi = head.y;
  int n = 0;
  if (head.w <= x) { lo = head.w; n = 1; } else hi = head.w;
  for (int l = 1; l < LEVEL_LAYERS; ++l) {
    vec4 depths = textureLod(map, vec3(uvFace.xy, layer + float(l)), 0.0);
    for (int k = 0; k < 4; ++k) {
      if (depths[k] <= x) { lo = depths[k]; n = 4 * l + k - 2; }
      else hi = min(hi, depths[k]);
    }
  }
  float f = hi > lo ? clamp((x - lo) / (hi - lo), 0.0, 1.0) : 1.0;
  float tauLo = -log(1.0 - float(n) / float(LEVELS) * absorbed);
  float tauHi = -log(1.0 - float(n + 1) / float(LEVELS) * absorbed);
  return mix(tauLo, tauHi, f);
}
#endif
