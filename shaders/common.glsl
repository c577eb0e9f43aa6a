// Shared by every pass: the medium in voxel space, lights, solids and the light-map layout.
// Positions are in the local frame (world minus the volume's centre, in world units), so
// far-from-origin volumes keep float precision; ray parameters t are world distances.

const float PI = 3.14159265358979;
// Optical depth at which a light-map ray counts as extinguished (transmittance 4.5e-5).
const float TAU_CUT = 8.0;

// The voxels (renderer/volume_upload.cpp): dense, texel n centred at voxel n; SPARSE, an atlas
// of bricks of (BLOCK + 1)^3 texels, block b's voxels BLOCK b .. BLOCK b + BLOCK.
layout(binding = 0) uniform sampler3D densityTex;
// Per block of BLOCK^3 voxels (voxel coordinates [BLOCK b, BLOCK (b + 1)]): the bits of its
// largest density, and its brick's atlas position (3 x 10 bits, in bricks).
layout(binding = 1) uniform usamplerBuffer blockTable;

uniform mat4 voxelFromLocal;  // affine
uniform vec3 volumeDims;      // the medium is the voxel-centre box [0, dims - 1]
uniform ivec3 blockCount;
uniform vec3 atlasTexel;      // SPARSE: 1 / the atlas's size in texels
uniform float densityScale;
uniform int volumeEmpty;      // 1: no medium at all
uniform float sceneEpsilon;   // world length far below any feature (1e-5 of the box diagonal)
float boxDiagonal() { return 1e5 * sceneEpsilon; }  // the medium box's diagonal, world units

struct LightData {
  vec4 radiance;        // rgb: color * intensity; w: type (0 directional, 1 point, 2 spot)
  vec4 position;        // xyz: local position; w: its first face in the camera pass's stacked maps
  vec4 direction;       // xyz: travel direction or spot axis; w: cos inner
  vec4 params;          // x: cos outer; y: faces (1 or 6); z: 1 if perspective; w: tan(half fov)
  mat4 lightFromLocal;  // light frame: +z along the light's travel (ortho) or the frustum axis
  mat4 localFromLight;
  vec4 ortho;           // xy: min corner of the ortho window; zw: its size
  vec4 map;             // x: ortho near depth; y: map size; z: 1 if the series is transmittance; w: depth range
};
layout(std140, binding = 0) uniform Lights { LightData lights[MAX_LIGHTS]; };  // std140 = std430 here: all vec4

struct SolidData {
  vec4 a;       // xyz: plane point / box min / sphere centre; w: type (0 plane, 1 box, 2 sphere)
  vec4 b;       // xyz: plane normal / box max; w: sphere radius
  vec4 albedo;
};
layout(std140, binding = 1) uniform Solids { SolidData solids[MAX_SOLIDS]; };
uniform int solidCount;

// The block holding voxel position v (the nearest one outside the box).
ivec3 blockOf(vec3 v) {
  return clamp(ivec3(floor(v / float(BLOCK))), ivec3(0), blockCount - 1);
}
uvec2 blockEntry(ivec3 b) {
  return texelFetch(blockTable, (b.z * blockCount.y + b.y) * blockCount.x + b.x).rg;
}

// Where a voxel texture holds voxel position v, for trilinear sampling. Outside the box both
// layouts read its zero border.
vec3 voxelTexCoord(vec3 v) {
#ifdef SPARSE
  ivec3 b = blockOf(v);
  uint at = blockEntry(b).y;
  vec3 brick = vec3(uvec3(at & 1023u, (at >> 10) & 1023u, at >> 20)) * float(BLOCK + 1);
  return (brick + clamp(v - vec3(b * BLOCK), 0.0, float(BLOCK)) + 0.5) * atlasTexel;
#else
  return (v + 0.5) / volumeDims;
#endif
}

float sigmaAtVoxel(vec3 v) {
  return densityScale * texture(densityTex, voxelTexCoord(v)).r;
}

// The largest extinction in the empty-space block holding voxel position v.
float blockMaxSigma(vec3 v) {
  return densityScale * uintBitsToFloat(blockEntry(blockOf(v)).x);
}

// Exit parameter of the empty-space block containing voxel position v (ray ov + t dv).
float blockExit(vec3 ov, vec3 dv, vec3 v) {
  vec3 lo = floor(v / float(BLOCK)) * float(BLOCK);
  vec3 hi = lo + float(BLOCK);
  vec3 tExit = max((lo - ov) / dv, (hi - ov) / dv);
  return min(min(tExit.x, tExit.y), tExit.z);
}

// Ray (local origin o, unit direction d) against the medium box: (tNear, tFar), empty if tNear >= tFar.
vec2 boxInterval(vec3 o, vec3 d) {
  if (volumeEmpty == 1) return vec2(1.0, 0.0);
  vec3 ov = (voxelFromLocal * vec4(o, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * d;
  vec3 inv = 1.0 / dv;  // +-inf on axis-parallel rays is what the slab test wants
  vec3 t0 = (vec3(0.0) - ov) * inv, t1 = (volumeDims - 1.0 - ov) * inv;
  vec3 tMin = min(t0, t1), tMax = max(t0, t1);
  // A parallel ray exactly on a face gives 0 * inf = NaN; max/min then take the other operand.
  float tNear = max(max(tMin.x, tMin.y), tMin.z);
  float tFar = min(min(tMax.x, tMax.y), tMax.z);
  return vec2(tNear, tFar);
}

// How far past a point or spot light at `position` its rays start (the shadow map's, and
// shadow rays toward x): some 8 float roundings of its distances, so that a light on a solid's
// surface does not find that surface at depth 0 in half its texels (random seed 10096).
float pastLight(vec3 position) {
  return 2e-6 * (length(position) + boxDiagonal());
}

// Nearest solid hit along o + t d with t in (tMin, tMax); returns tMax when none.
float solidHit(vec3 o, vec3 d, float tMin, float tMax, out vec3 normal, out vec3 albedo) {
  float best = tMax;
  normal = vec3(0.0, 0.0, 1.0);
  albedo = vec3(0.0);
  for (int i = 0; i < solidCount; ++i) {
    SolidData s = solids[i];
    int type = int(s.a.w);
    float t = tMax;
    vec3 n = vec3(0.0);
    if (type == 0) {
      float denom = dot(d, s.b.xyz);
      if (abs(denom) > 1e-12) {
        t = dot(s.a.xyz - o, s.b.xyz) / denom;
        n = s.b.xyz;
      }
    } else if (type == 1) {
      vec3 inv = 1.0 / d;
      vec3 t0 = (s.a.xyz - o) * inv, t1 = (s.b.xyz - o) * inv;
      vec3 lo = min(t0, t1), hi = max(t0, t1);
      float tn = max(max(lo.x, lo.y), lo.z), tf = min(min(hi.x, hi.y), hi.z);
      if (tn <= tf) {
        bool entering = tn > tMin;
        t = entering ? tn : tf;
        n = vec3(equal(entering ? lo : hi, vec3(t))) * (entering ? -sign(d) : sign(d));
      }
    } else {
      vec3 oc = o - s.a.xyz;
      float bq = dot(oc, d);
      float c = dot(oc, oc) - s.b.w * s.b.w;
      // An origin on the sphere to some 8 float roundings (a light on its surface) is taken as
      // exactly on it: else rounding puts a root just past 0 on a ray that leaves the sphere
      // nearly along its surface, and a light on a sphere shadowed the texels beside its
      // tangent plane (random seed 10096).
      if (abs(c) < 1e-6 * s.b.w * (s.b.w + length(o) + length(s.a.xyz))) c = 0.0;
      float disc = bq * bq - c;
      if (disc >= 0.0) {
        float root = sqrt(disc);
        t = -bq - root > tMin ? -bq - root : -bq + root;
        n = (o + t * d - s.a.xyz) / s.b.w;
      }
    }
    if (t > tMin && t < best) {
      best = t;
      normal = normalize(n);
      albedo = s.albedo.rgb;
    }
  }
  return best;
}

// 1 - exp(-x) without cancellation for small x.
float oneMinusExp(float x) {
  return x < 1e-3 ? x * (1.0 - 0.5 * x * (1.0 - x / 3.0)) : 1.0 - exp(-x);
}

float henyeyGreenstein(float cosTheta, float g) {
  float denom = 1.0 + g * g - 2.0 * g * cosTheta;
  return (1.0 - g * g) / (4.0 * PI * denom * sqrt(denom));
}

// Cube faces for perspective maps of lights inside the box: columns right, up, forward.
mat3 cubeFace(int f) {
  if (f == 0) return mat3(vec3(0, 0, -1), vec3(0, 1, 0), vec3(1, 0, 0));
  if (f == 1) return mat3(vec3(0, 0, 1), vec3(0, 1, 0), vec3(-1, 0, 0));
  if (f == 2) return mat3(vec3(1, 0, 0), vec3(0, 0, -1), vec3(0, 1, 0));
  if (f == 3) return mat3(vec3(1, 0, 0), vec3(0, 0, 1), vec3(0, -1, 0));
  if (f == 4) return mat3(vec3(1, 0, 0), vec3(0, 1, 0), vec3(0, 0, 1));
  return mat3(vec3(-1, 0, 0), vec3(0, 1, 0), vec3(0, 0, -1));
}

// The light ray of map texel (texel.xy, face texel.z): local origin o, unit direction d. The
// map's depth s of a point is its t along this ray.
void texelRay(LightData L, ivec3 texel, out vec3 o, out vec3 d) {
  vec2 uv = (vec2(texel.xy) + 0.5) / L.map.y;
  if (L.params.z == 0.0) {
    vec3 p = vec3(L.ortho.xy + uv * L.ortho.zw, L.map.x);
    o = (L.localFromLight * vec4(p, 1.0)).xyz;
    d = L.direction.xyz;
  } else {
    vec3 q = vec3((2.0 * uv - 1.0) * L.params.w, 1.0);
    if (L.params.y == 6.0) q = cubeFace(texel.z) * q;
    o = L.position.xyz;
    d = normalize(mat3(L.localFromLight) * q);
  }
}

// Where x falls in light L's map: xy = uv, z = the face's layer among all lights' faces;
// s = depth along the texel's ray; texelWorld = the texel's footprint at x. False when x lies
// outside the map.
bool mapCoord(LightData L, vec3 x, out vec3 uvFace, out float s, out float texelWorld) {
  vec3 p = (L.lightFromLocal * vec4(x, 1.0)).xyz;
  if (L.params.z == 0.0) {
    uvFace = vec3((p.xy - L.ortho.xy) / L.ortho.zw, 0.0);
    s = p.z - L.map.x;
    texelWorld = max(L.ortho.z, L.ortho.w) / L.map.y;
  } else {
    int face = 0;
    if (L.params.y == 6.0) {
      vec3 a = abs(p);
      face = a.x >= a.y && a.x >= a.z ? (p.x > 0.0 ? 0 : 1) : a.y >= a.z ? (p.y > 0.0 ? 2 : 3) : (p.z > 0.0 ? 4 : 5);
      p = transpose(cubeFace(face)) * p;
    }
    if (p.z <= 0.0) return false;
    uvFace = vec3(p.xy / (p.z * L.params.w) * 0.5 + 0.5, float(face));
    s = length(p);
    texelWorld = s * 2.0 * L.params.w / L.map.y;
  }
  uvFace.z += L.position.w;  // the light's first face in the stacked map layers
  return all(greaterThanEqual(uvFace.xy, vec2(0.0))) && all(lessThanEqual(uvFace.xy, vec2(1.0)));
}

#ifdef COEFFICIENTS
// Per face of a light map: (Kstart, Kcut, tau(Kcut), sigma(Kcut)), the three warp knots, then
// four coefficients a layer.
const int LAYERS_PER_FACE = 2 + COEFFICIENTS / 4;

// The series is fitted over u in [0, 1], a piecewise-linear warp of x in [0, 1] (the position
// in [Kstart, Kcut]) with u(knot j) = (j + 1) / 4: the knots are where the light's
// transmittance falls to 3/4, 1/2 and 1/4, so steep parts of tau get as many samples and
// cosines as soft ones. Knots (0.25, 0.5, 0.75) are no warp.
int warpSegment(vec3 knots, float x) {
  return int(x >= knots.x) + int(x >= knots.y) + int(x >= knots.z);
}
float warpToU(vec3 knots, float x) {
  int j = warpSegment(knots, x);
  float a = j == 0 ? 0.0 : knots[j - 1], b = j == 3 ? 1.0 : knots[j];
  return (float(j) + clamp((x - a) / max(b - a, 1e-30), 0.0, 1.0)) * 0.25;
}
float warpToX(vec3 knots, float u) {
  int j = min(int(u * 4.0), 3);
  float a = j == 0 ? 0.0 : knots[j - 1], b = j == 3 ? 1.0 : knots[j];
  return a + (u * 4.0 - float(j)) * (b - a);
}

// The cosine series c0 / 2 + sum_k c_k cos(k pi x) at x in [0, 1], by the Chebyshev
// recurrence: cCur = cos(k pi x), starting at k = 0 with cos(-pi x) before it.
float cosineSeries(vec4 c[COEFFICIENTS / 4], float x) {
  float c1 = cos(PI * x), cPrev = c1, cCur = 1.0;
  float sum = -0.5 * c[0].x;
  for (int j = 0; j < COEFFICIENTS / 4; ++j)
    for (int k = 0; k < 4; ++k) {
      sum += c[j][k] * cCur;
      float cNext = 2.0 * c1 * cCur - cPrev;
      cPrev = cCur;
      cCur = cNext;
    }
  return sum;
}

// The light transmittance a texel's series stands for at x, clamped to its range: the series
// is optical depth (clamped to [0, tauCut]) or, with transmittanceBasis, transmittance itself.
float seriesTransmittance(vec4 c[COEFFICIENTS / 4], float x, bool transmittanceBasis, float tauCut) {
  float v = cosineSeries(c, x);
  return transmittanceBasis ? clamp(v, exp(-tauCut), 1.0) : exp(-clamp(v, 0.0, tauCut));
}
#endif
