// The OpenCL programs the network's passes build with the default model's shapes, for
// ProgramCache::prebuild: compiled up front, on every core (in worker processes where the
// application names a worker command, as the rayonet tool does: PoCL compiles one program at
// a time per process), instead of as the first forward or training step reaches each kernel
// (a first run on a fresh cache is almost all compiling). A program missing here is still
// built when first used, and one listed but unused costs only its compile. The options of
// the families a device profile parameterises come from the ops' own functions, so the list
// follows the profile; tests/model/test_network_programs.cpp checks that an inference pass
// builds nothing past its list; no test yet runs a training step against the training list.
#pragma once

#include <vector>

#include "runtime/device_profile.hpp"
#include "runtime/program_cache.hpp"

namespace rayonet {

// The encoder and the decoder's inference path (reconstruct, eval).
std::vector<ProgramRequest> inference_programs(const DeviceProfile& profile);

// A training step: forward and backward of the training path, losses, Adam.
std::vector<ProgramRequest> training_programs(const DeviceProfile& profile);

}  // namespace rayonet
