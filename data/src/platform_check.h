#pragma once
// Private: what makes a parsed platform unusable although every field is a finite number
// (radians per count or the wheel Jacobian overflowing, a rank-deficient layout).

#include <omniloc/data/platform.h>

#include <string>

namespace omniloc::data::detail {

// Empty when the platform's kinematics are finite and of rank 3; else the reason and the
// field it comes from (`field` set to the YAML key).
// check_encoder = false skips radians per count (platforms built in code may leave it 0).
std::string kinematicsProblem(const Platform& platform, std::string& field, bool check_encoder = true);

}  // namespace omniloc::data::detail
