// OpenVDB 11's HalfGrid: 16-bit float values, grid type "Tree_half_5_4_3". OpenVDB 10 reads and
// writes it once the type is registered, which loadVolume does.
#pragma once

#include <openvdb/math/Half.h>
#include <openvdb/openvdb.h>

namespace haze {

using HalfGrid = openvdb::Grid<openvdb::tree::Tree4<openvdb::math::half, 5, 4, 3>::Type>;

}  // namespace haze
