// A seeded population of simulated subjects (docs/simulated-operator.md).
#pragma once

#include <cstdint>
#include <vector>

#include "operator/sim_operator.hpp"

namespace vap::simop {

// `count` subjects "s01".."sNN", the same for the same seed.
std::vector<Subject> draw_population(std::uint64_t seed, int count);

}  // namespace vap::simop
