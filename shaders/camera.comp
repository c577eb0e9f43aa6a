// Camera pass: one view ray per pixel through solids and the medium. The light's optical depth
// at each sample comes from the AFM (METHOD_AFM) or from a light march (METHOD_DUAL).
//
// Per view step [t, t + dt] sigma is taken constant (its midpoint value) and each light's
// optical depth tau_l linear between the step's ends, so the step's in-scattering integral is
// exact under those assumptions:
//   int_0^dt sigma e^(-sigma s) e^(-(tau_a + k s)) ds = sigma dt e^(-tau_a) phi((sigma + k) dt),
// with k = (tau_b - tau_a) / dt and phi(u) = (1 - e^(-u)) / u. It reduces to the usual
// albedo (1 - e^(-sigma dt)) when tau_l is constant, and stays right in media so dense that
// the light is extinguished within one step (the lit skin of the medium). With T = e^-tau,
// e^-tau_a phi(u) = (T_a - e^(-sigma dt) T_b) / u: one exponential per light and step, the
// light's T at the step's end, which the next step starts from.
//
// What a scene does not need is left out at compile time (Renderer::cameraProgram): EMISSION,
// LOCAL_LIGHTS (point and spot lights) and SOLIDS are defined only for scenes that have them,
// since llvmpipe executes both sides of a branch under a mask, and the loops over LIGHT_COUNT
// lights unroll, so each light's state stays in registers.
#include "common.glsl"
#include "levels.glsl"
#include "slices.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(rgba32f, binding = 0) uniform writeonly image2D outImage;

uniform vec3 cameraPosition;  // local frame
uniform vec3 cameraForward, cameraRight, cameraUp;
uniform float tanHalfFovY;
uniform ivec2 imageSize;
uniform ivec2 tileOrigin;  // this dispatch's first pixel
uniform vec3 albedo;
uniform float anisotropy;
uniform vec3 background;
uniform int transparent;
uniform float viewStepWorld;
uniform float lightStepWorld;  // dual
uniform float minStepWorld;    // the shortest step either march takes: 1e-6 of the box diagonal

// A step whose optical depth would exceed STIFF_RETRY (a dense skin, a stiff medium) is taken
// again, shorter: optical depth STIFF_TARGET at the extinction it found. The steps then grow
// back by doubling. Ordinary volumes at the presets stay below it (the dense smoke reaches 13
// at draft), so only stiff media pay for it.
const float STIFF_RETRY = 16.0, STIFF_TARGET = 2.0;

#ifdef EMISSION
// Emission (SPEC §1): a second grid, seen along the view ray only, on the density's block or,
// EMISSION_LATTICE, on a lattice of its own.
layout(binding = EMISSION_BINDING) uniform sampler3D emissionTex;
#ifdef EMISSION_LATTICE
uniform mat4 emissionTexFromVoxel;
#endif
layout(binding = BLACKBODY_BINDING) uniform sampler1D blackbodyTex;  // colour over [BLACKBODY_MIN, BLACKBODY_MAX] K
uniform int emissionMode;      // 1 color, 2 blackbody
uniform vec3 emissionScale;    // color: color * intensity; blackbody: intensity in x
uniform float temperatureScale;

// Emitted radiance per unit length at voxel position v.
vec3 emissionAt(vec3 v) {
#ifdef EMISSION_LATTICE
  float e = texture(emissionTex, (emissionTexFromVoxel * vec4(v, 1.0)).xyz).r;
#else
  float e = max(texture(emissionTex, voxelTexCoord(v)).r, 0.0);
#endif
  if (emissionMode == 1) return emissionScale * e;
  // Blackbody: sigma_SB T^4 / pi * 1e-6 times the colour, as Blender's Principled Volume.
  float kelvin = temperatureScale * e;
  float texels = float(textureSize(blackbodyTex, 0));
  float u = clamp((kelvin - BLACKBODY_MIN) / (BLACKBODY_MAX - BLACKBODY_MIN), 0.0, 1.0);
  vec3 colour = textureLod(blackbodyTex, (u * (texels - 1.0) + 0.5) / texels, 0.0).rgb;
  float t2 = kelvin * kelvin;
  return emissionScale.x * BLACKBODY_SCALE * t2 * t2 * colour;
}

// Where a sub-step of optical depth x reads its emission, as a fraction of the sub-step from
// its start: the mean of the view transmittance's weight e^-(x u) over u in [0, 1], so that the
// sub-step is exact for j linear along it at constant sigma. It is the midpoint where the
// medium is thin (x -> 0) and 1 / x where it is dense: a dense medium is seen by its first
// optical depth, and the midpoint read random scene 219 (a camera inside the cloud at density
// scale 28) 6.6% off at `preview` (docs/RENDERING.md, the emission paragraph).
float emissionPoint(float x) { return x > 1e-3 ? 1.0 / x - 1.0 / (exp(x) - 1.0) : 0.5; }
#endif

const float TAU_MAX = 80.0;  // optical depths are clamped here: e^-80 is 0 for any output

// Spot cone factor of light L for the unit direction `travel` from the light toward x.
float spotCone(LightData L, vec3 travel) {
  float cosInner = L.direction.w, cosOuter = L.params.x, cosAngle = dot(L.direction.xyz, travel);
  return cosInner > cosOuter ? smoothstep(cosOuter, cosInner, cosAngle) : step(cosOuter, cosAngle);
}

// Light i as seen from x: unit direction toward the light, arriving radiance scale E, distance.
vec3 lightArrival(int i, vec3 x, out vec3 toLight, out float distance) {
  LightData L = lights[i];
  toLight = -L.direction.xyz;
  distance = 1e30;
#ifdef LOCAL_LIGHTS
  int type = int(L.radiance.w);
  if (type == 0) return L.radiance.rgb;
  vec3 offset = L.position.xyz - x;
  float r2 = dot(offset, offset);
  distance = sqrt(r2);
  toLight = distance > 0.0 ? offset / distance : vec3(0.0, 0.0, 1.0);
  vec3 E = L.radiance.rgb / max(r2, sceneEpsilon * sceneEpsilon);  // finite at the light point itself
  if (type == 2) E *= spotCone(L, -toLight);
  return E;
#else
  return L.radiance.rgb;
#endif
}

// Exact visibility of light i through the solids at x (a surface point lifted off its
// surface, see main). A sun's ray leaves x; a point or spot light's leaves the light and stops
// some 8 float roundings short of x. So a light on a solid's surface (a lamp on the floor
// plane, or random seed 10096's light on a sphere) lights what it faces: the surface's hit at
// the light is at 0, where solidHit finds it exactly, not at the far end of a ray from x, where
// float rounding put it before or past the light at random (nearly tangent rays on a sphere
// by as much as 1e-5 of the distance).
float castShadowRay(int i, vec3 x) {
  vec3 n, a;
  LightData L = lights[i];
  if (int(L.radiance.w) == 0) return solidHit(x, -L.direction.xyz, sceneEpsilon, 1e30, n, a) < 1e30 ? 0.0 : 1.0;
  vec3 toward = x - L.position.xyz;
  float distance = length(toward);
  float reach = distance - 1e-6 * (length(x) + distance);
  return solidHit(L.position.xyz, toward / distance, pastLight(L.position.xyz), reach, n, a) < reach ? 0.0 : 1.0;
}

// Optical depth from x toward light i by a light march: dual's at every sample, and both
// methods' at a solid's point (see main).
float marchOpticalDepth(int i, vec3 x) {
  vec3 toLight;
  float distance;
  lightArrival(i, x, toLight, distance);
  vec2 box = boxInterval(x, toLight);
  float tStart = max(box.x, 0.0), tEnd = min(box.y, distance);
  if (!(tEnd > tStart)) return 0.0;
  vec3 ov = (voxelFromLocal * vec4(x, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * toLight;
  float tau = 0.0;
  // From a dense block the first steps grow from one of optical depth STIFF_TARGET at the
  // block's largest extinction, doubling up to the light step: a sample in a lit skin sees
  // the thin layer between it and the light.
  float sigmaMax = blockMaxSigma(ov + tStart * dv);
  if (sigmaMax * lightStepWorld > STIFF_RETRY)
    for (float h = max(STIFF_TARGET / sigmaMax, minStepWorld); h < lightStepWorld && tStart < tEnd && tau < TAU_MAX;
         h *= 2.0) {
      float step = min(h, tEnd - tStart);
      tau += sigmaAtVoxel(ov + (tStart + 0.5 * step) * dv) * step;
      tStart += step;
    }
  if (!(tEnd > tStart) || tau >= TAU_MAX) return min(tau, TAU_MAX);
  int steps = max(1, int(ceil((tEnd - tStart) / lightStepWorld)));
  float dt = (tEnd - tStart) / float(steps);
  // Four samples per iteration: llvmpipe's loop budget (see main) counts iterations.
  for (int m = 0; m < steps; m += 4)
    for (int j = 0; j < 4; ++j)
      if (m + j < steps) tau += sigmaAtVoxel(ov + (tStart + (float(m + j) + 0.5) * dt) * dv) * dt;
  return min(tau, TAU_MAX);
}

#ifdef METHOD_AFM
// Every light's map layers, one light after another (LightData.position.w: its first face).
#ifdef SLICES
layout(binding = LIGHT_MAP_BINDING) uniform sampler3D lightMaps;
layout(binding = LIGHT_KNOTS_BINDING) uniform sampler2DArray lightKnots;
#else
layout(binding = LIGHT_MAP_BINDING) uniform sampler2DArray lightMaps;
#endif
layout(binding = SHADOW_MAP_BINDING) uniform sampler2DArray shadowMaps;

// Where the bound textures hold position uv of light i's map, `stack` texels a side: a light's
// own texels fill the corner of a stack as large as the largest map (stackInto), and a read
// stays half a texel inside them, as the clamp to the edge of its own texture would. The far
// bound stays a thousandth of a texel short of the last texel's centre, so that no filter or
// gather footprint reaches the stack's padding (undefined: a NaN there times a zero weight
// would still be NaN).
vec2 stackCoord(int i, vec2 uv, vec2 stack) {
  float size = lights[i].map.y;
  return clamp(uv * size, vec2(0.5), vec2(size - 0.501)) / stack;
}

#if defined(SLICES) || defined(CHANNELS)
// Optical depth toward light i at depth s of its map at (uv, face), from its slices or levels,
// and its tail (levels.glsl): past a cut the first march goes on at the last segment's slope,
// the refining pass marches it (addTails).
float mapOpticalDepth(int i, vec3 uvFace, float s, out vec3 tail) {
  vec3 at = vec3(stackCoord(i, uvFace.xy, vec2(textureSize(lightMaps, 0).xy)), uvFace.z);
#ifdef SLICES
  float tau = slicesLookup(lightMaps, lightKnots, at, s, lights[i].map.w, tail);
#else
  float tau = levelsLookup(lightMaps, at, s, lights[i].map.w, tail);
#endif
#ifndef REFINE
  tau += tail.x * tail.z * tail.y;
#endif
  return min(tau, TAU_MAX);
}
#else

// Light transmittance at depth s reconstructed from one map texel: 1 before Kstart, the cosine
// series on [Kstart, Kcut] (in the warped u), then optical depth continuing straight at the extinction found at Kcut.
float texelTransmittance(ivec3 texel, float s, bool transmittanceBasis) {
  vec4 range = texelFetch(lightMaps, texel, 0);  // Kstart, Kcut, tau(Kcut), sigma(Kcut)
  if (s <= range.x || !(range.y > range.x)) return 1.0;
  float x01 = (s - range.x) / (range.y - range.x);
  if (x01 >= 1.0) return exp(-min(range.z + range.w * (s - range.y), TAU_MAX));
  vec3 knots = texelFetch(lightMaps, texel + ivec3(0, 0, 1), 0).xyz;
  vec4 c[COEFFICIENTS / 4];
  for (int j = 0; j < COEFFICIENTS / 4; ++j) c[j] = texelFetch(lightMaps, texel + ivec3(0, 0, 2 + j), 0);
  return seriesTransmittance(c, warpToU(knots, x01), transmittanceBasis, range.z);
}

// Optical depth toward light i at depth s of its map at (uv, face), from its cosine series.
// The four nearest texels are reconstructed, then their transmittances blended: texels cover
// different [Kstart, Kcut] ranges, so blending their coefficients would mix unrelated functions.
float mapOpticalDepth(int i, vec3 uvFace, float s, out vec3 tail) {
  tail = vec3(0.0);  // past Kcut the series' own extrapolation
  LightData L = lights[i];
  int size = int(L.map.y);
  int layer = int(uvFace.z) * LAYERS_PER_FACE;
  vec2 texelPos = uvFace.xy * float(size) - 0.5;
  ivec2 base = ivec2(floor(texelPos));
  vec2 w = texelPos - vec2(base);
  float transmittance = 0.0;
  for (int k = 0; k < 4; ++k) {
    ivec2 offset = ivec2(k & 1, k >> 1);
    float weight = (offset.x == 1 ? w.x : 1.0 - w.x) * (offset.y == 1 ? w.y : 1.0 - w.y);
    if (weight == 0.0) continue;
    ivec3 texel = ivec3(clamp(base + offset, ivec2(0), ivec2(size - 1)), layer);
    transmittance += weight * texelTransmittance(texel, s, L.map.z == 1.0);
  }
  return min(-log(max(transmittance, exp(-TAU_MAX))), TAU_MAX);
}
#endif

// Where light i's perspective map reads x; false behind the light. Beyond a frustum's sides a
// lookup reads the frustum's edge texels (stackCoord clamps). A frustum aimed at the box has
// only rays that miss the box there, so that reads 0, as outside the map; a spot's frustum
// around its cone (fitPerspective in renderer/light_map.cpp) has medium but no light beyond
// its sides, and a view step across its edge then takes the light's optical depth between two
// lookups that both follow the medium, not between one of them and 0.
bool perspectiveMapCoord(int i, vec3 x, out vec3 uvFace, out float s) {
  float texelWorld;
  if (mapCoord(lights[i], x, uvFace, s, texelWorld)) return true;
  return lights[i].params.y == 1.0 && (lights[i].lightFromLocal * vec4(x, 1.0)).z > 0.0;
}

// Light i's visibility through the solids at x in the medium (0 or 1). The shadow map answers
// where it is sure: the four texels around x agree, each solid depth clearly beyond x (lit) or
// clearly before it (shadowed). Elsewhere (a shadow's edge, a solid's surface, the map's border,
// outside the map) an exact ray is cast, so the map's texels never blur or shift a shadow.
float visibilityAt(int i, vec3 x) {
#ifndef SOLIDS
  return 1.0;
#else
  vec3 uvFace;
  float s, texelWorld;
  if (mapCoord(lights[i], x, uvFace, s, texelWorld)) {
    float size = lights[i].map.y;
    vec2 texelPos = uvFace.xy * size;
    if (all(greaterThanEqual(texelPos, vec2(0.5))) && all(lessThanEqual(texelPos, vec2(size - 0.5)))) {
      vec4 depths = textureGather(shadowMaps, vec3(stackCoord(i, uvFace.xy, vec2(textureSize(shadowMaps, 0).xy)), uvFace.z));
      float margin = 2.0 * texelWorld;
      if (all(greaterThan(depths, vec4(s + margin)))) return 1.0;
      if (all(lessThan(depths, vec4(s - margin)))) return 0.0;
    }
  }
  return castShadowRay(i, x);
#endif
}

#else

float visibilityAt(int i, vec3 x) {
#ifdef SOLIDS
  return castShadowRay(i, x);
#else
  return 1.0;
#endif
}
#endif

#ifdef SOLIDS
// The lit share of the view step [s, s + dt] for light i, from its visibility at the step's
// ends: where they differ a shadow's edge crosses the step. The first march takes half, and
// adds the light it gathers there to the pixel's leftOut, since the share may be anything; the
// REFINE pass finds the edge by bisection, to 1/32 of the step, so the first march holds no
// loop for it and pixels whose edges matter little are not marched again. Taken at the step's
// midpoint instead, a dense medium lit past a shadow's edge converged only at first order with
// the view steps (random seed 542, docs/VALIDATION.md: 2.0% at `final`).
float litShare(int i, vec3 entry, vec3 dir, float s, float dt, float atStart, float atEnd) {
  if (atStart == atEnd) return atEnd;
#ifdef REFINE
  float a = 0.0, b = 1.0;  // the edge lies between these shares of the step
  for (int k = 0; k < 5; ++k) {
    float m = 0.5 * (a + b);
    if (visibilityAt(i, entry + (s + m * dt) * dir) == atStart) a = m;
    else b = m;
  }
  float edge = 0.5 * (a + b);
  return atStart == 1.0 ? edge : 1.0 - edge;
#else
  return 0.5;
#endif
}
#endif

// The mean over the view step [s0, s1] (ray entry + s dir) of E(x) p(cos theta) for point or
// spot light i, without any clamp of r. Seen from the light, a point at angle phi along the
// ray has r = d / cos(phi) and dt = d dphi / cos^2(phi), so the inverse square integrates
// exactly: int dt / r^2 = (phi1 - phi0) / d. The phase function and a soft cone, which also
// vary fast near the light, are integrated in phi by 3-point Gauss-Legendre on parts of at
// most angularPart radians (at most MAX_ANGULAR_PARTS): a step far from the light spans a
// tiny angle and takes one part, the few near it as many as their angle needs. A hard cone's
// jump would take up to a part's share with it whatever the view steps, so a hard spot's step
// is first cut to the angles inside its cone (hardConeArc, once a ray). A ray through the
// light point itself (d = 0) takes d = sceneEpsilon, so it stays finite.
#ifdef LOCAL_LIGHTS
const int MAX_ANGULAR_PARTS = 64;
uniform float angularPart;  // radians: finer for a peaked phase function or a soft cone edge

// Where a view ray passes a point or spot light: its closest approach, at t = tClosest on the
// ray, at distance d (at least sceneEpsilon), the light toward unit nPerp from there.
struct Passing {
  vec3 nPerp;
  float d, tClosest;
};

Passing closestApproach(vec3 position, vec3 entry, vec3 dir) {
  vec3 rel = position - entry;
  float tClosest = dot(rel, dir);
  vec3 toLightPerp = rel - tClosest * dir;
  float d = max(length(toLightPerp), sceneEpsilon);
  return Passing(toLightPerp / d, d, tClosest);
}

#ifdef HARD_SPOTS
// Per view ray and light, set by startRay: the angles phi (pointLightStep) inside a hard spot's
// cone, all of them (-pi, pi) for other lights.
vec2 hardSpotArc[MAX_LIGHTS];

// The angles phi at which the ray (its closest approach toward nPerp) lies inside hard spot
// L's cone. Along the ray the angle to the axis has cos theta = axis . travel(phi) = A sin(phi)
// + B cos(phi) = R cos(phi - mid), at least cos outer within acos(cos outer / R) of mid: one
// arc of the ray's (-pi / 2, pi / 2), mid in (-pi, pi] as atan gives it.
vec2 hardConeArc(LightData L, vec3 dir, vec3 nPerp) {
  float A = dot(L.direction.xyz, dir), B = -dot(L.direction.xyz, nPerp), R = length(vec2(A, B)), c = L.params.x;
  if (R <= c) return vec2(PI, -PI);  // never inside
  vec2 arc = atan(A, B) + vec2(-1.0, 1.0) * acos(c / R);
  // Mesa's acos and asin are polynomial fits, and the arc's ends move a narrow beam's light by
  // their error (asin's took 0.16% off a 5-degree spot's pixels, acos's 0.03%); a Newton step on
  // the sines that travel(phi) uses takes them to where the Gauss nodes see the edge (0.013%).
  for (int k = 0; k < 2; ++k) {
    float slope = A * cos(arc[k]) - B * sin(arc[k]);
    if (abs(slope) > 1e-3 * R) arc[k] -= (A * sin(arc[k]) + B * cos(arc[k]) - c) / slope;
  }
  return arc;
}
#endif

// Per view ray and light, set by startRay: where the ray passes each point or spot light.
Passing passing[MAX_LIGHTS];

vec3 pointLightStep(int i, vec3 dir, float s0, float s1) {
  LightData L = lights[i];
  vec3 nPerp = passing[i].nPerp;  // from the ray's closest point toward the light
  float d = passing[i].d, tClosest = passing[i].tClosest;
  float a = (s0 - tClosest) / d, b = (s1 - tClosest) / d;
  // atan(b) - atan(a) without cancellation when both are large and alike.
  float dPhi = a * b > -1.0 ? atan((b - a) / (1.0 + a * b)) : atan(b) - atan(a);
#ifdef ISOTROPIC_POINTS
  // Point lights only, in an isotropic medium: p = 1 / 4 pi, and nothing is left to integrate.
  return L.radiance.rgb * (dPhi / d) / (4.0 * PI * (s1 - s0));
#else
  float phi0 = atan(a);
#ifdef HARD_SPOTS
  // The step cut to the cone. A step wholly inside keeps its dPhi: where the ray passes the
  // light closely and the step lies far from it (a point light at the camera, d = sceneEpsilon),
  // phi0 + dPhi rounds to phi0, and the difference took the light away (random seed 10072 on
  // axes: a lamp at the camera and a hard spot, the lamp's light lost in the pixels whose rays
  // pass it, 4% over the image in both methods).
  const vec2 arc = hardSpotArc[i];
  if (phi0 < arc.x || phi0 + dPhi > arc.y) {
    float phiEnd = min(phi0 + dPhi, arc.y);
    phi0 = max(phi0, arc.x);
    dPhi = max(phiEnd - phi0, 0.0);
  }
#endif
  int parts = clamp(int(ceil(dPhi / angularPart)), 1, MAX_ANGULAR_PARTS);
  float part = dPhi / float(parts);
  const float NODE = 0.7745966692, W_OUTER = 5.0 / 18.0, W_CENTRE = 8.0 / 18.0;
  float angular = 0.0;
  for (int k = 0; k < parts; ++k)
    for (int q = -1; q <= 1; ++q) {
      float phi = phi0 + (float(k) + 0.5 + float(q) * NODE * 0.5) * part;
      vec3 travel = sin(phi) * dir - cos(phi) * nPerp;  // the light's direction at that point
      float weight = q == 0 ? W_CENTRE : W_OUTER;
      float cone = int(L.radiance.w) == 2 ? spotCone(L, travel) : 1.0;
      angular += weight * cone * henyeyGreenstein(dot(travel, -dir), anisotropy);
    }
  return L.radiance.rgb * (dPhi / d) * angular / (float(parts) * (s1 - s0));
#endif
}
#endif

// Per view ray and light, set by startRay: a sun's E p, the same all along the ray, and (afm)
// its map coordinates (u, v, depth), affine in the ray's s: sunMapAt0 + s sunMapPerS, so a
// step's lookup needs no transform. Point and spot lights (LOCAL_LIGHTS) take neither.
vec3 sunLit[MAX_LIGHTS], sunMapAt0[MAX_LIGHTS], sunMapPerS[MAX_LIGHTS];

void startRay(vec3 entry, vec3 dir) {
  for (int i = 0; i < LIGHT_COUNT; ++i) {
    LightData L = lights[i];
    sunLit[i] = L.radiance.rgb * henyeyGreenstein(dot(L.direction.xyz, -dir), anisotropy);
#ifdef METHOD_AFM
    vec3 p = (L.lightFromLocal * vec4(entry, 1.0)).xyz, perS = mat3(L.lightFromLocal) * dir;
    sunMapAt0[i] = vec3((p.xy - L.ortho.xy) / L.ortho.zw, p.z - L.map.x);
    sunMapPerS[i] = vec3(perS.xy / L.ortho.zw, perS.z);
#endif
#ifdef LOCAL_LIGHTS
    if (int(L.radiance.w) != 0) passing[i] = closestApproach(L.position.xyz, entry, dir);
#endif
#ifdef HARD_SPOTS
    hardSpotArc[i] = vec2(-PI, PI);
    if (int(L.radiance.w) == 2 && !(L.direction.w > L.params.x)) hardSpotArc[i] = hardConeArc(L, dir, passing[i].nPerp);
#endif
  }
}

#if defined(METHOD_AFM) && defined(MAP_STAND_IN)
// A benchmark's stand-in for a lookup (RenderTuning::mapLookup, MapLookup's values): 1 the
// light's arithmetic alone; with the slices map also 2 one unfiltered fetch of its slices,
// 3 one trilinear fetch of them, 4 its knots' fetches.
float mapStandIn(int i, vec3 uvFace, float depth) {
  float tau = 0.01 * depth;
  uvFace.xy = stackCoord(i, uvFace.xy, vec2(textureSize(lightMaps, 0).xy));
#if defined(SLICES) && MAP_STAND_IN > 1
  vec3 at = sliceCoord(lightMaps, uvFace, clamp(depth / lights[i].map.w, 0.0, 1.0));
#if MAP_STAND_IN == 2
  ivec3 size = textureSize(lightMaps, 0);
  tau += texelFetch(lightMaps, ivec3(min(at * vec3(size), vec3(size - 1))), 0).r;
#elif MAP_STAND_IN == 3
  tau += textureLod(lightMaps, at, 0.0).r;
#else
  for (int l = 0; l < KNOT_LAYERS; ++l)
    tau += dot(textureLod(lightKnots, vec3(uvFace.xy, float(KNOT_LAYERS) * uvFace.z + float(l)), 0.0), vec4(1.0));
#endif
#endif
  return tau;
}
#endif

// Optical depth toward light i from entry + s dir on the view ray, and its tail (addTails).
float opticalDepthOnRay(int i, vec3 entry, vec3 dir, float s, out vec3 tail) {
  tail = vec3(0.0);
#ifdef METHOD_AFM
  vec3 c = sunMapAt0[i] + s * sunMapPerS[i], uvFace = vec3(c.xy, lights[i].position.w);
  float depth = c.z;
  bool inMap = all(greaterThanEqual(c.xy, vec2(0.0))) && all(lessThanEqual(c.xy, vec2(1.0)));
#ifdef LOCAL_LIGHTS
  if (lights[i].params.z != 0.0) inMap = perspectiveMapCoord(i, entry + s * dir, uvFace, depth);
#endif
#ifdef MAP_STAND_IN
  return inMap ? mapStandIn(i, uvFace, depth) : 0.0;
#else
  return inMap ? mapOpticalDepth(i, uvFace, depth, tail) : 0.0;
#endif
#else
  return marchOpticalDepth(i, entry + s * dir);  // the classical dual ray marching: no tail
#endif
}

#if defined(METHOD_AFM) && (defined(SLICES) || defined(CHANNELS))
#define MAP_TAILS 1
#endif

// The tail of a lookup past its map ray's cut (MAP_TAILS). The slices and levels maps hold only
// the first TAU_CUT of each ray; past it a lookup goes on at the last segment's slope, a guess
// (tail = (cutShare, the depth past the cut, the slope) from mapOpticalDepth). A step whose two
// ends lie past a cut gathers light through that guess, which may be off by as much as it
// gives, and the first march adds it to the pixel's leftOut. The REFINE pass, which takes the
// pixels whose leftOut matters (Renderer::render: a camera inside a dense cloud lit through tau
// far past the cut sees nothing else), marches the rest of tau from x toward the light back to
// the cut's depth instead, so that it converges as a light march does. Only that pass holds the
// tail's march: llvmpipe took the first march 1.5x as long with it in the march loop, tails or
// not.
#if defined(REFINE) && defined(MAP_TAILS)
// The tails of every light's lookup at x, marched at once: one loop over steps around unrolled
// loops over the lights (a loop in each light's lookup probably kept llvmpipe from unrolling
// the loops over lights). A light's march stops where what is left would add less than `negligible`
// (radiance) at the phase function's largest value phaseMax: e^-tau E phaseMax <= negligible.
void addTails(vec3 x, inout float tau[MAX_LIGHTS], vec3 tail[MAX_LIGHTS], float negligible, float phaseMax) {
  vec3 at[MAX_LIGHTS], perStep[MAX_LIGHTS];
  float stepLength[MAX_LIGHTS], gathered[MAX_LIGHTS], limit[MAX_LIGHTS];
  int steps[MAX_LIGHTS], most = 0;
  vec3 ov = (voxelFromLocal * vec4(x, 1.0)).xyz;
  for (int i = 0; i < LIGHT_COUNT; ++i) {
    vec3 toLight;
    float distance;
    vec3 E = lightArrival(i, x, toLight, distance) * phaseMax;
    limit[i] = negligible > 0.0 ? min(log(max(E.r, max(E.g, E.b)) / negligible), TAU_MAX) : TAU_MAX;
    vec2 box = boxInterval(x, toLight);
    float t0 = max(box.x, 0.0), t1 = tail[i].x > 0.0 && limit[i] > tau[i] ? min(box.y, tail[i].y) : t0;
    steps[i] = t1 > t0 ? int(ceil((t1 - t0) / lightStepWorld)) : 0;
    stepLength[i] = steps[i] > 0 ? (t1 - t0) / float(steps[i]) : 0.0;
    vec3 dv = mat3(voxelFromLocal) * toLight;
    at[i] = ov + (t0 + 0.5 * stepLength[i]) * dv;
    perStep[i] = stepLength[i] * dv;
    gathered[i] = 0.0;
    most = max(most, steps[i]);
  }
  // Four samples an iteration: llvmpipe's loop budget (see main) counts iterations.
  for (int m = 0; m < most; m += 4)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < LIGHT_COUNT; ++i)
        if (m + j < steps[i] && tau[i] + tail[i].x * gathered[i] < limit[i])
          gathered[i] += sigmaAtVoxel(at[i] + float(m + j) * perStep[i]) * stepLength[i];
  for (int i = 0; i < LIGHT_COUNT; ++i) tau[i] = min(tau[i] + tail[i].x * gathered[i], TAU_MAX);
}
#endif

// E p of light i over the view step [s0, s1]: a sun's from startRay, a point light's
// integrated along the step.
vec3 lightOnStep(int i, vec3 dir, float s0, float s1) {
#ifdef LOCAL_LIGHTS
  if (int(lights[i].radiance.w) != 0) return pointLightStep(i, dir, s0, s1);
#endif
  return sunLit[i];
}

#if defined(METHOD_AFM) && defined(SLICES) && !defined(LOCAL_LIGHTS)
// A sun's slices lookup costs about two density fetches, so every iteration takes one at its
// end, across empty blocks and unlit steps too, and each step starts from the depths the one
// before it ended at (the ray's entry: read before the march).
const bool LOOKUP_EVERY_STEP = true;
#else
// A light march, a levels or DCT lookup, or a point light's map coordinates and its
// integration along the step cost more than the restarts: empty blocks and unlit steps take
// none, and the first lit step after them reads the depths at its start, records them, and
// takes the same step again (haze-bench measures the map kinds).
const bool LOOKUP_EVERY_STEP = false;
#endif

#ifdef METHOD_AFM
// An iteration's step holds SAMPLES_PER_LOOKUP sub-steps (Quality::samplesPerLookup), each
// sampled at its midpoint, and reads each light once, at its end: the light's optical depth
// runs linear between reads, the quadrature's own assumption over a longer step.
const int SUBSTEPS = SAMPLES_PER_LOOKUP;
#else
const int SUBSTEPS = 1;  // dual: a light march at every view sample (SPEC §1)
#endif

// e^-tau_a phi(u) from T_a = e^-tau_a and e^-u = viewStepT T_b / T_a, stable near u = 0.
float attenuatedPhi(float u, float lightTStart, float lightTEnd, float viewStepT) {
  return abs(u) < 1e-3 ? lightTStart * (1.0 - 0.5 * u + u * u / 6.0) : (lightTStart - viewStepT * lightTEnd) / u;
}

// The march runs in chunks of at most chunkIterations steps per dispatch, its state kept in
// images between dispatches: llvmpipe ends any invocation after 65535 loop iterations in all
// (LP_MAX_TGSI_LOOP_ITERATIONS, shared by every loop of a shader), which a fine dual march
// exceeds, and short dispatches also stay clear of GPU watchdogs.
layout(rgba32f, binding = 1) uniform image2D marchState;    // radiance rgb, view transmittance
layout(rgba32f, binding = 2) uniform image2D marchRange;    // s, sEnd, tauStart valid, done
layout(rgba32f, binding = 3) uniform image2D lightDepthsA;  // tauStart of lights 0-3
layout(rgba32f, binding = 4) uniform image2D lightDepthsB;  // tauStart of lights 4-7
// leftOut; the pixel's mean over its channels less it (at least 0), what the pixel is at least.
layout(rgba32f, binding = 5) uniform image2D leftOutImage;
uniform float refineAbove;  // REFINE: the leftOut above which a pixel is marched again
uniform float stopBelow;    // REFINE: what the rest of a ray may add where the march stops
uniform float emissionBound;  // the largest emitted radiance a unit length (EMISSION; else 0)
uniform int firstChunk, lastChunk;
uniform int chunkIterations;
uniform int skipEmpty, earlyStop;  // RenderTuning: both 1 unless a benchmark measures them

#ifdef LOCAL_LIGHTS
// How close the rest of the view ray, entry + t dir for t in [s, sEnd], passes light i's point.
float distanceToRest(int i, vec3 entry, vec3 dir, float s, float sEnd) {
  vec3 rel = lights[i].position.xyz - entry;
  return length(rel - clamp(dot(rel, dir), s, sEnd) * dir);
}
#endif

// The most the rest of the view ray, [s, sEnd], can add per unit of view transmittance where it
// starts: each light's in-scattering at the phase function's largest value (a point or spot
// light's E / r^2 at r, its distance from the rest; `scattering` 0 leaves it out), and its
// light on a solid at the end; the emission at the grid's largest over the rest's length; the
// background.
float restBound(vec3 entry, vec3 dir, float s, float sEnd, float phaseMax, float scattering) {
  float bound = (transparent == 1 ? 0.0 : max(background.r, max(background.g, background.b))) + emissionBound * (sEnd - s);
  const float perLight = scattering * phaseMax * max(albedo.r, max(albedo.g, albedo.b)) + (solidCount > 0 ? 1.0 / PI : 0.0);
  for (int i = 0; i < LIGHT_COUNT; ++i) {
    float E = max(lights[i].radiance.r, max(lights[i].radiance.g, lights[i].radiance.b));
#ifdef LOCAL_LIGHTS
    if (int(lights[i].radiance.w) != 0) {
      float r = distanceToRest(i, entry, dir, s, sEnd);
      E /= max(r * r, sceneEpsilon * sceneEpsilon);
    }
#endif
    bound += E * perLight;
  }
  return bound;
}

#ifdef LOCAL_LIGHTS
// The view step from s, at most dt long, near point and spot lights in a medium of extinction up
// to sigmaMax: at most k times the larger of its distance r from each light and a twentieth of
// a mean free path, with k = 38.4 / view_steps (a tenth at `final`'s 384), so that it converges
// as the view steps grow. A step integrates E / r^2 exactly (pointLightStep) but takes sigma at
// its midpoint, the view transmittance as if E were even along it, and the light's tau linear
// between its ends, which near a light has a kink (tau grows as sigma r); in a dense medium
// that darkened the glow around a light inside it by a few percent where it outshines the rest
// of the image (random seeds 227 and 530, docs/VALIDATION.md). A ray pays a few dozen steps more
// near each light it passes, and none where a mean free path is longer than its steps.
float nearLightK() { return 38.4 * viewStepWorld / boxDiagonal(); }

float stepNearLights(vec3 entry, vec3 dir, float s, float dt, float sigmaMax) {
  for (int i = 0; i < LIGHT_COUNT; ++i) {
    if (int(lights[i].radiance.w) == 0) continue;
    float r = distanceToRest(i, entry, dir, s, s + dt);
    dt = min(dt, max(nearLightK() * max(r, 0.05 / sigmaMax), minStepWorld));
  }
  return dt;
}

// Whether stepNearLights may shorten any step of the ray: whether its line passes a point or
// spot light closer than its longest step over k (its closest approach, from startRay). Most
// rays pass none, and skip it.
bool passesNearLights() {
  for (int i = 0; i < LIGHT_COUNT; ++i)
    if (int(lights[i].radiance.w) != 0 && nearLightK() * passing[i].d < float(SUBSTEPS) * viewStepWorld) return true;
  return false;
}
#endif

// Whether the rest of the view ray, [s, sEnd] at view transmittance viewT, is marched (the
// early stop, RenderTuning::earlyStop). From a sun it adds at most viewT albedo p E, so it is
// left out below viewT 1e-4. A point or spot light that the rest passes at r gives it up to
// E / r^2 past any view transmittance (a light deep in a dense medium still shows through it),
// so the threshold shrinks by (r / diagonal)^2 for each: what is left out is then no more than
// a sun's of E at the box's diagonal, and a ray through a light is marched to its end. What the
// stop adds of the background, a solid and emission where it stops (restBound without the
// scattering) joins the pixel's leftOut: a dim medium in front of a bright background, as seen
// from a camera inside a dense cloud, is far off there. The REFINE pass marches on until all
// the rest could add is below stopBelow, a ten thousandth of the image's mean.
bool restMatters(float viewT, vec3 entry, vec3 dir, float s, float sEnd, float phaseMax) {
  const float threshold = earlyStop == 1 ? 1e-4 : 0.0;
  if (viewT > threshold) return true;
#ifdef REFINE
  return viewT * restBound(entry, dir, s, sEnd, phaseMax, 1.0) > stopBelow;
#else
#ifdef LOCAL_LIGHTS
  const float diagonal = boxDiagonal();
  for (int i = 0; i < LIGHT_COUNT; ++i)
    if (int(lights[i].radiance.w) != 0) {
      float r = distanceToRest(i, entry, dir, s, sEnd) / diagonal;
      if (viewT > threshold * r * r) return true;
    }
#endif
  return false;
#endif
}

// What the march did (MarchCounts), as 64-bit counts in pairs of uints (low, high): each
// invocation adds its own counts once per chunk.
layout(std430, binding = 2) buffer Counts { uint counts[12]; };
const int MISSED_BOX = 0, SAMPLES = 2, EMPTY_SKIPS = 4, EARLY_STOPS = 6, SURFACES = 8, REFINED_RAYS = 10;
void addCount(int counter, uint n) {
  uint before = atomicAdd(counts[counter], n);
  if (before + n < before) atomicAdd(counts[counter + 1], 1u);  // carry
}

void main() {
  ivec2 pixel = tileOrigin + ivec2(gl_GlobalInvocationID.xy);
  if (pixel.x >= imageSize.x || pixel.y >= imageSize.y) return;

  // Pinhole ray through the pixel centre; row 0 is the top of the image.
  vec2 ndc = (vec2(pixel) + 0.5) / vec2(imageSize) * 2.0 - 1.0;
  float aspect = float(imageSize.x) / float(imageSize.y);
  vec3 dir = normalize(cameraForward + tanHalfFovY * (ndc.x * aspect * cameraRight - ndc.y * cameraUp));
  vec3 origin = cameraPosition;

  // Resume the march, or start it. Positions along the ray are entry + s dir, s measured from
  // where the ray enters the box, so a far camera does not cost float precision in the box.
  vec2 box = boxInterval(origin, dir);
  float t0 = max(box.x, 0.0);
  vec3 entry = origin + t0 * dir;
  vec3 radiance = vec3(0.0);
  float viewT = 1.0, s = 0.0, sEnd;
  float tauStart[MAX_LIGHTS], lightTStart[MAX_LIGHTS];  // each light's tau and T = e^-tau at s
  bool pastCut[MAX_LIGHTS];  // whether tauStart[i] was read past its map ray's cut (MAP_TAILS)
  for (int i = 0; i < MAX_LIGHTS; ++i) {
    tauStart[i] = 0.0;
    pastCut[i] = false;
  }
  // The first march's bound on what it left out: the light gathered through lookups past a
  // map's cut (MAP_TAILS) and on steps a shadow's edge crosses (litShare), and what an early
  // stop adds behind the medium (restMatters).
  float leftOut = 0.0;
  bool haveStart = LOOKUP_EVERY_STEP;  // tauStart holds each light's optical depth at s
  const float phaseMax = henyeyGreenstein(1.0, abs(anisotropy));  // the phase function's largest value
  startRay(entry, dir);
#ifdef LOCAL_LIGHTS
  const bool nearLights = passesNearLights();
#endif
  if (firstChunk == 1) {
    vec3 n, a;
    sEnd = min(box.y, solidHit(origin, dir, 0.0, 1e30, n, a)) - t0;
#ifdef REFINE
    const vec4 first = imageLoad(leftOutImage, pixel);
    if (!(first.r > refineAbove)) return;  // what it left out does not matter
    addCount(REFINED_RAYS, 1u);
#else
    if (!(box.y > t0)) addCount(MISSED_BOX, 1u);
#endif
    if (LOOKUP_EVERY_STEP && s < sEnd) {
      vec3 tail[MAX_LIGHTS];
      for (int i = 0; i < LIGHT_COUNT; ++i) {
        tauStart[i] = opticalDepthOnRay(i, entry, dir, 0.0, tail[i]);
        pastCut[i] = tail[i].x > 0.0;
      }
#if defined(REFINE) && defined(MAP_TAILS)
      addTails(entry, tauStart, tail, 0.0, phaseMax);
#endif
    }
  } else {
    vec4 range = imageLoad(marchRange, pixel);
    if (range.w == 1.0) return;
    vec4 state = imageLoad(marchState, pixel);
    radiance = state.rgb;
    viewT = state.a;
    s = range.x;
    sEnd = range.y;
    haveStart = range.z == 1.0;
    leftOut = imageLoad(leftOutImage, pixel).r;
    vec4 depthsA = imageLoad(lightDepthsA, pixel), depthsB = imageLoad(lightDepthsB, pixel);
    // Stored as -1 - tau where read past the cut (pastCut).
    for (int i = 0; i < LIGHT_COUNT; ++i) {
      float stored = i < 4 ? depthsA[i] : depthsB[i - 4];
      pastCut[i] = stored < 0.0;
      tauStart[i] = pastCut[i] ? -1.0 - stored : stored;
    }
  }
  for (int i = 0; i < LIGHT_COUNT; ++i) lightTStart[i] = exp(-tauStart[i]);

  // Medium: march [0, sEnd], skipping empty blocks, stopping once the view is opaque. The last
  // thousandth of a step (or of a ray shorter than one) is left out, so each iteration
  // advances by more than a float ulp.
  vec3 ov = (voxelFromLocal * vec4(entry, 1.0)).xyz;
  vec3 dv = mat3(voxelFromLocal) * dir;
#ifdef SOLIDS
  float visibleAtS[MAX_LIGHTS], visibleWhere = -1.0;  // each light's visibility at s = visibleWhere
#endif
  const float sDone = sEnd - 1e-3 * min(viewStepWorld, sEnd);
  uint sampleCount = 0u, skipCount = 0u;
  float stepCap = viewStepWorld;  // the sub-step, below the view step after an optically thick one
  for (int iteration = 0; iteration < chunkIterations && s < sDone && restMatters(viewT, entry, dir, s, sEnd, phaseMax); ++iteration) {
    // The iteration's step [s, s + dt]: SUBSTEPS sub-steps of h, each sampled at its midpoint.
    float dt = min(float(SUBSTEPS) * stepCap, sEnd - s), h = dt / float(SUBSTEPS);
    vec3 first = ov + (s + 0.5 * h) * dv;
    uint blockMax = blockEntry(blockOf(first)).x;
#ifdef STEP_OPTICAL_DEPTH
    // RenderTuning::viewStepOpticalDepth: shorter steps where the block is dense.
    float blockSigma = densityScale * uintBitsToFloat(blockMax);
    if (blockSigma * h > STEP_OPTICAL_DEPTH) {
      h = max(STEP_OPTICAL_DEPTH / blockSigma, minStepWorld);
      dt = float(SUBSTEPS) * h;
      first = ov + (s + 0.5 * h) * dv;
    }
#endif
#ifdef LOCAL_LIGHTS
    if (nearLights && blockMax != 0u) {
      float near = stepNearLights(entry, dir, s, dt, densityScale * uintBitsToFloat(blockMax));
      if (near < dt) {
        dt = near;
        h = dt / float(SUBSTEPS);
        first = ov + (s + 0.5 * h) * dv;
      }
    }
#endif
    vec3 subStep = h * dv;  // sub-step j samples at first + j subStep
    // A step whose first sample lies in an empty block would sample nothing there: jump to the
    // block's exit instead. The exit lies beyond that sample, so every iteration advances >= h / 2.
    bool skip = skipEmpty == 1 && blockMax == 0u;
    float sigma[SUBSTEPS], sigmaMax = 0.0;
    for (int j = 0; j < SUBSTEPS; ++j) sigma[j] = 0.0;
    bool starting = false;  // dual: this iteration only reads the depths at s
    if (skip) {
      dt = max(blockExit(ov, dv, first), s + 0.5 * h) - s;
      stepCap = viewStepWorld;
      ++skipCount;
    } else {
      sampleCount += uint(SUBSTEPS);
      for (int j = 0; j < SUBSTEPS; ++j) {
        sigma[j] = sigmaAtVoxel(first + float(j) * subStep);
        sigmaMax = max(sigmaMax, sigma[j]);
      }
      if (sigmaMax * h > STIFF_RETRY && h > 1.5 * minStepWorld) {
        stepCap = max(STIFF_TARGET / sigmaMax, minStepWorld);
        continue;
      }
      starting = !LOOKUP_EVERY_STEP && LIGHT_COUNT > 0 && sigmaMax > 0.0 && !haveStart;
      if (!starting) stepCap = min(viewStepWorld, 2.0 * stepCap);
    }
    if (!LOOKUP_EVERY_STEP && sigmaMax <= 0.0) {
#ifdef EMISSION
      if (!skip)
        for (int j = 0; j < SUBSTEPS; ++j) radiance += viewT * emissionAt(first + float(j) * subStep) * h;
#endif
      s += dt;
      haveStart = false;
      continue;
    }
    // Each light's optical depth is read once an iteration, at the step's end (see
    // LOOKUP_EVERY_STEP), so the march holds one lookup per light, not a second one in a
    // branch, which llvmpipe would run (masked) on every step.
    float tauEnd[MAX_LIGHTS], tauShare[MAX_LIGHTS], lightTEnd[MAX_LIGHTS], lightTRatio[MAX_LIGHTS], visible[MAX_LIGHTS];
    vec3 tail[MAX_LIGHTS];
    const float sLookup = starting ? s : s + dt;
    for (int i = 0; i < LIGHT_COUNT; ++i) tauEnd[i] = opticalDepthOnRay(i, entry, dir, sLookup, tail[i]);
#if defined(REFINE) && defined(MAP_TAILS)
    // Light past a cut that would add less than a ten thousandth of the radiance gathered so
    // far, or than stopBelow, over this step's view transmittance, is left out (addTails'
    // negligible), as the early stop leaves out the rest of a ray.
    addTails(entry + sLookup * dir, tauEnd, tail, max(1e-4 * max(radiance.r, max(radiance.g, radiance.b)), stopBelow) / viewT, phaseMax);
#endif
    bool bothPastCut[MAX_LIGHTS];  // whether both ends of the step were read past a cut
    for (int i = 0; i < LIGHT_COUNT; ++i) {
      bothPastCut[i] = pastCut[i] && tail[i].x > 0.0;
      pastCut[i] = tail[i].x > 0.0;
      lightTEnd[i] = exp(-tauEnd[i]);
      tauShare[i] = (tauEnd[i] - tauStart[i]) / float(SUBSTEPS);  // each sub-step's
      lightTRatio[i] = SUBSTEPS == 1 ? 1.0 : exp(-tauShare[i]);
      tauStart[i] = tauEnd[i];
      visible[i] = 1.0;
    }
    haveStart = true;
    if (starting) {
      for (int i = 0; i < LIGHT_COUNT; ++i) lightTStart[i] = lightTEnd[i];
      continue;
    }
#ifdef SOLIDS
    if (visibleWhere != s)
      for (int i = 0; i < LIGHT_COUNT; ++i) visibleAtS[i] = visibilityAt(i, entry + s * dir);
    for (int i = 0; i < LIGHT_COUNT; ++i) {
      // Short of the step's end by more than the shadow ray's own offset (at most half the
      // step): a ray that ends on a solid would otherwise see the solid's surface lit.
      float atEnd = visibilityAt(i, entry + (s + dt - min(4.0 * sceneEpsilon, 0.5 * dt)) * dir);
      visible[i] = litShare(i, entry, dir, s, dt, visibleAtS[i], atEnd);
      visibleAtS[i] = atEnd;
    }
    visibleWhere = s + dt;
#endif
    for (int j = 0; j < SUBSTEPS; ++j) {
      float viewStepT = exp(-sigma[j] * h);
      vec3 inScatter = vec3(0.0);
      for (int i = 0; i < LIGHT_COUNT; ++i) {
        float tb = j == SUBSTEPS - 1 ? lightTEnd[i] : lightTStart[i] * lightTRatio[i];
        vec3 lit = visible[i] * lightOnStep(i, dir, s + float(j) * h, s + float(j + 1) * h);
        vec3 gathered = lit * (sigma[j] * h * attenuatedPhi(sigma[j] * h + tauShare[i], lightTStart[i], tb, viewStepT));
        inScatter += gathered;
#if (defined(MAP_TAILS) || defined(SOLIDS)) && !defined(REFINE)
        // Both ends past a cut: the step's light comes through the slope's guess at the tail,
        // which may be off by as much as it gathers; so does a step a shadow's edge crosses
        // (litShare).
        if (bothPastCut[i] || visible[i] == 0.5) {
          gathered *= viewT * albedo;
          leftOut += max(gathered.r, max(gathered.g, gathered.b));
        }
#endif
        lightTStart[i] = tb;
      }
      radiance += viewT * albedo * inScatter;
#ifdef EMISSION
      // Emission over the sub-step, exact for constant sigma and j linear along it:
      // Tv j (1 - e^-sigma h) / sigma, j read where the sub-step's view transmittance weighs.
      if (!skip)
        radiance += viewT * emissionAt(first + (float(j) + emissionPoint(sigma[j] * h) - 0.5) * subStep) *
                    (sigma[j] > 0.0 ? oneMinusExp(sigma[j] * h) / sigma[j] : h);
#endif
      viewT *= viewStepT;
    }
    s += dt;
  }

  if (sampleCount > 0u) addCount(SAMPLES, sampleCount);
  if (skipCount > 0u) addCount(EMPTY_SKIPS, skipCount);
  const bool stoppedEarly = s < sDone && !restMatters(viewT, entry, dir, s, sEnd, phaseMax);
  bool finished = !(s < sDone) || stoppedEarly || lastChunk == 1;
  if (stoppedEarly) addCount(EARLY_STOPS, 1u);
#ifndef REFINE
  if (stoppedEarly) leftOut += viewT * restBound(entry, dir, s, sEnd, phaseMax, 0.0);
#endif
  if (!finished) {
    imageStore(marchState, pixel, vec4(radiance, viewT));
    imageStore(marchRange, pixel, vec4(s, sEnd, haveStart ? 1.0 : 0.0, 0.0));
    imageStore(leftOutImage, pixel, vec4(leftOut));
    float stored[MAX_LIGHTS];
    for (int i = 0; i < MAX_LIGHTS; ++i) stored[i] = pastCut[i] ? -1.0 - tauStart[i] : tauStart[i];
    imageStore(lightDepthsA, pixel, vec4(stored[0], stored[1], stored[2], stored[3]));
    imageStore(lightDepthsB, pixel, vec4(stored[4], stored[5], stored[6], stored[7]));
    return;
  }

  // What lies behind the medium: a solid lit through the maps, or the background.
  vec3 solidNormal, solidAlbedo;
  float tSolid = solidHit(origin, dir, 0.0, 1e30, solidNormal, solidAlbedo);
  vec3 behind = transparent == 1 ? vec3(0.0) : background;
  float alpha = transparent == 1 ? 1.0 - viewT : 1.0;
  if (tSolid < 1e30) {
    addCount(SURFACES, 1u);
    vec3 x = origin + tSolid * dir;
    // SPEC §1's n: the plane's own normal, a sphere's or a box's outward one, whichever side
    // the camera sees (a plane seen from behind is lit by the lights on its normal's side).
    vec3 n = solidNormal;
    vec3 shaded = vec3(0.0), lit[MAX_LIGHTS];
    // x off its surface by some 8 float roundings of its distances (so its own solid never
    // shadows it) and no more: a shadow ray lifted further would miss what grazes it (random
    // seed 10003: 1e-4 of the diagonal lit a pixel a sphere's silhouette shadows).
    const vec3 above = x + n * 1e-6 * (length(origin) + tSolid);
    // The solids' visibility and the medium's optical depth toward each light are cast and
    // marched, in afm too: a surface point needs them once a light, not once a step. A map's
    // four texels blend light rays that may pass on either side of a hard edge (the medium
    // box's, seen edge-on from the light), and a surface grazed by the light has its own depth
    // in some of the shadow map's texels and another solid's in the rest, all before it (random
    // seed 67: a floor under a lamp beneath a box, black along a line); a surface shows either
    // at full contrast (docs/RENDERING.md, "Solids").
    float tau[MAX_LIGHTS];
    for (int i = 0; i < LIGHT_COUNT; ++i) {
      vec3 toLight;
      float distance;
      lit[i] = lightArrival(i, x, toLight, distance) * max(0.0, dot(n, toLight));
      tau[i] = 0.0;
      if (lit[i] == vec3(0.0)) continue;  // facing away, or outside a spot's cone
      lit[i] *= castShadowRay(i, above);
      if (lit[i] == vec3(0.0)) continue;
      tau[i] = marchOpticalDepth(i, above);
    }
    for (int i = 0; i < LIGHT_COUNT; ++i) shaded += lit[i] * exp(-tau[i]);
    behind = solidAlbedo / PI * shaded;
    alpha = 1.0;
  }
  imageStore(marchRange, pixel, vec4(s, sEnd, 0.0, 1.0));
  const vec3 pixelRadiance = max(radiance + viewT * behind, vec3(0.0));
#ifndef REFINE
  const vec3 atLeast = max(pixelRadiance - leftOut, vec3(0.0));
  imageStore(leftOutImage, pixel, vec4(leftOut, (atLeast.r + atLeast.g + atLeast.b) / 3.0, 0.0, 0.0));
#endif
  imageStore(outImage, pixel, vec4(pixelRadiance, clamp(alpha, 0.0, 1.0)));
}
