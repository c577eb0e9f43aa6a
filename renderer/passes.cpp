// What the passes share; see passes.h.
#include "passes.h"

namespace haze::pass {

// The volume uniforms every pass shares (common.glsl).
void setVolumeUniforms(GLuint program, const GpuVolume& volume, const Scene& scene) {
  set(program, "voxelFromLocal", glm::mat4(volume.voxelFromLocal));
  set(program, "volumeDims", glm::vec3(volume.dims));
  set(program, "densityScale", float(scene.densityScale));
  set(program, "volumeEmpty", volume.empty ? 1 : 0);
  set(program, "sceneEpsilon", float(1e-5 * volume.diagonalWorld));
  set(program, "blockCount", volume.blocks);
  set(program, "atlasTexel", volume.atlasTexel);
  glBindTextureUnit(0, volume.textures->density.name());
  glBindTextureUnit(1, volume.textures->blockTable.name());
}

Buffer solidsBuffer(const Scene& scene, const GpuVolume& volume) {
  std::vector<SolidGpu> solids;
  for (const Solid& s : scene.solids) {
    glm::dvec3 a = s.a - volume.originWorld;
    // A plane by its point nearest the local origin: a point given far off would cost its
    // hits the float precision the shaders' offsets off surfaces count on.
    if (s.type == SolidType::Plane) a = s.b * glm::dot(a, s.b);
    glm::dvec3 b = s.type == SolidType::Box ? s.b - volume.originWorld : s.b;
    solids.push_back({glm::vec4(glm::vec3(a), float(int(s.type))), glm::vec4(glm::vec3(b), float(s.radius)),
                      glm::vec4(glm::vec3(s.albedo), 0)});
  }
  solids.resize(Limits::kMaxSolids);  // the uniform block's fixed size
  Buffer buffer = createBuffer(GLsizeiptr(solids.size() * sizeof(SolidGpu)), solids.data());
  glBindBufferBase(GL_UNIFORM_BUFFER, 1, buffer.name());
  return buffer;
}

// The light's own parameters in the local frame; the map projection is filled by fitProjection.
LightGpu lightBasics(const Light& light, const GpuVolume& volume) {
  LightGpu g{};
  g.radiance = glm::vec4(glm::vec3(light.color * light.intensity), float(int(light.type)));
  g.position = glm::vec4(glm::vec3(light.position - volume.originWorld), 0.0f);
  g.direction = glm::vec4(glm::vec3(light.direction), float(std::cos(glm::radians(light.innerDeg))));
  g.params = glm::vec4(float(std::cos(glm::radians(light.outerDeg))), 1, 0, 1);
  return g;
}

int mapLayersPerFace(MapKind kind, int coefficients) {
  return kind == MapKind::Slices ? coefficients : kind == MapKind::Levels ? coefficients / 4 : 2 + coefficients / 4;
}

Error tooManyMapLayers(long total, long most) {
  return Error(ErrorCode::InvalidScene, "lights",
               "their maps need " + std::to_string(total) + " texture layers in one render and this GPU offers " +
                   std::to_string(most) +
                   " (a light inside or around the volume has a cube map of 6 faces, each of "
                   "quality.coefficients slices): use fewer such lights, fewer coefficients, or quality.map \"levels\"");
}

// Lights and solids are uniform blocks, not storage buffers: every invocation reads the same
// light, and llvmpipe reads uniform blocks as scalars instead of per-lane gathers.
void bindLights(const std::vector<LightGpu>& lights, Buffer& buffer) {
  std::vector<LightGpu> data = lights;
  data.resize(kMaxLights);  // the uniform block's fixed size
  buffer = createBuffer(GLsizeiptr(data.size() * sizeof(LightGpu)), data.data());
  glBindBufferBase(GL_UNIFORM_BUFFER, 0, buffer.name());
}

Texture voxelTexture(glm::ivec3 texels) {
  Texture texture = createTexture(GL_TEXTURE_3D);
  glTextureStorage3D(texture.name(), 1, GL_R32F, texels.x, texels.y, texels.z);
  for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    glTextureParameteri(texture.name(), wrap, GL_CLAMP_TO_EDGE);
  glTextureParameteri(texture.name(), GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  glTextureParameteri(texture.name(), GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  return texture;
}

void uploadBox(const Texture& texture, glm::ivec3 at, glm::ivec3 size, const float* voxels) {
  glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
  glTextureSubImage3D(texture.name(), 0, at.x, at.y, at.z, size.x, size.y, size.z, GL_RED, GL_FLOAT, voxels);
}

}  // namespace haze::pass
