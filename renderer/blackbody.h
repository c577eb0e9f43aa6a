// The colour and brightness of a black body as Blender's Principled Volume emits it (SPEC §1,
// emission mode "blackbody"; docs/DCC.md has the formula and its check).
#pragma once

#include <glm/glm.hpp>

namespace haze {

// Temperatures outside this range take the colour at its end, as Cycles does.
inline constexpr double kBlackbodyMinKelvin = 800, kBlackbodyMaxKelvin = 12000;

// Linear Rec.709 colour of a black body at `kelvin` at luminance 1, as Cycles computes it
// (measured: blackbody.cpp), negative channels kept as Cycles keeps them; the camera pass clamps
// the final pixel at 0.
glm::dvec3 blackbodyColor(double kelvin);

// sigma_SB / pi times Cycles' 1e-6: the factor of T^4 in blackbodyEmission, and in the shader.
inline constexpr double kBlackbodyScale = 5.670373e-8 * 1e-6 / 3.14159265358979323846;

// Emitted radiance per unit length for intensity 1: kBlackbodyScale T^4 blackbodyColor(T).
glm::dvec3 blackbodyEmission(double kelvin);

}  // namespace haze
