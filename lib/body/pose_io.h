// Reading pose.npz (DESIGN.md §2): `poses` (N,72) axis-angle, 24 SMPL joints, global orient first — or the
// AMASS SMPL-H layout (N,156), whose first 66 values are the body and whose SMPL hand joints become zero;
// optional `betas` (N,B) or (B,) and `trans` (N,3) or (3,). A single pose may be stored without the N axis.
#pragma once

#include <string>
#include <vector>

#include "body/body_model.h"
#include "io/npz.h"

namespace gh::body {

// Every pose in the archive; throws InputError naming the file and key for wrong shapes or non-finite values.
std::vector<BodyPose> PosesFromNpz(const io::Npz& npz);

}  // namespace gh::body
