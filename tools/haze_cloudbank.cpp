// haze-cloudbank: writes the procedural cloud bank (cloud_bank.h) to a .vdb file, for the
// large-volume benchmark (docs/PERFORMANCE.md).
#include <iostream>
#include <optional>

#include "cloud_bank.h"
#include "command_line.h"

int main(int argc, char** argv) {
  std::string outFile;
  haze::CloudBankSpec spec;
  int seed = 1;
  haze::CommandLine options("haze-cloudbank");
  options.operand("OUT.vdb", "the file to write", haze::text(outFile));
  options.value("--width", "VOXELS", "extent in x and z (default 3300)", haze::positive(spec.size.x));
  options.value("--height", "VOXELS", "extent in y (default 300)", haze::positive(spec.size.y));
  options.value("--clouds", "N", "clusters of puffs (default 1350: about 80 million active voxels)",
                haze::positive(spec.clouds));
  options.value("--seed", "N", "random seed (default 1)", haze::positive(seed));
  if (std::optional<int> status = options.parseOrStatus(argc, argv)) return *status;
  spec.size.z = spec.size.x;
  spec.seed = std::uint32_t(seed);
  haze::CloudBankStats stats = haze::writeCloudBank(outFile, spec);
  std::cout << outFile << ": " << stats.activeVoxels << " active voxels in the index box [" << stats.boxMin.x << ", "
            << stats.boxMin.y << ", " << stats.boxMin.z << "] .. [" << stats.boxMax.x << ", " << stats.boxMax.y << ", "
            << stats.boxMax.z << "]\n";
  return 0;
}
