// An independent CPU rendering of SPEC §1 for the tests: it reads the file with OpenVDB itself
// (each grid trilinear through its own transform, OpenVDB's BoxSampler), marches every view and
// light ray in double precision at a fixed fraction of a voxel, and shares nothing with the
// renderer but the scene's types and the blackbody table (checked against Cycles on its own).
#pragma once

#include <filesystem>

#include "image.h"
#include "scene.h"

namespace haze::test {

// `stepVoxels`: the march step, in the smallest voxel edge of the file's grids. The scene must
// give a camera. Light steps near a point or spot light shrink with the distance to it.
Image renderReference(const std::filesystem::path& file, const Scene& scene, double stepVoxels = 0.25);

}  // namespace haze::test
