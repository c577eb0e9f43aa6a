// OpenVDB 11's HalfGrid: 16-bit float values, grid type "Tree_half_5_4_3". OpenVDB 10 reads and
// writes it once the type is registered, which loadVolume does.
#pragma once

#include <openvdb/math/Half.h>
#include <openvdb/openvdb.h>

namespace haze {

using HalfGrid = openvdb::Grid<openvdb::tree::Tree4<openvdb::math::half, 5, 4, 3>::Type>;

// `from`'s voxels and tiles with their values cast to To's, and its transform and metadata
// (name, class).
template <typename To, typename From>
typename To::Ptr convertGrid(const From& from) {
  auto to = To::create(std::make_shared<typename To::TreeType>(from.tree()));
  to->setTransform(from.transform().copy());
  to->insertMeta(from);
  return to;
}

}  // namespace haze
