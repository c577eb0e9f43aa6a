// Shadow-map pass (only for scenes with solids): per light-map texel, the depth s of the first
// solid along the texel's light ray. Ortho rays look along the whole line, so a solid behind
// the near plane still shadows what lies beyond it.
#include "common.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(r32f, binding = 0) uniform writeonly image2DArray shadowImage;

uniform int lightIndex;

void main() {
  LightData L = lights[lightIndex];
  ivec3 texel = ivec3(gl_GlobalInvocationID);
  if (texel.x >= int(L.map.y) || texel.y >= int(L.map.y)) return;
  vec3 o, d, normal, albedo;
  texelRay(L, texel, o, d);
  float tMin = L.params.z == 0.0 ? -1e30 : pastLight(o);
  float depth = solidHit(o, d, tMin, 1e30, normal, albedo);
  imageStore(shadowImage, texel, vec4(depth));
}
