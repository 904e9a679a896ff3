// Reading pose.npz (DESIGN.md §2): `poses` (N,72) axis-angle, 24 SMPL joints, global orient first — or the
// AMASS SMPL-H layout (N,156), whose first 66 values are the body and whose SMPL hand joints become zero;
// optional `betas` (N,B) or (B,) and `trans` (N,3) or (3,). A single pose may be stored without the N axis.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "body/body_model.h"
#include "io/npz.h"

namespace gh::body {

// Every pose in the archive; throws InputError naming the file and key for wrong shapes or non-finite values.
std::vector<BodyPose> PosesFromNpz(const io::Npz& npz);

// The pose values as one PLY header comment (docs/formats.md), `source_pose axis_angle A0 … A71 betas B0 …
// trans X Y Z`, in round-trip precision: smpl2gs writes it beside `pose FILE index I`, so a PLY carries the
// pose it was made in also when the pose.npz came through a pipe or is gone.
std::string SourcePoseComment(const BodyPose& pose);

// That comment read back from a header's comments; nullopt when there is none. Throws InputError naming
// `source` and "comment 'source_pose'" when it is malformed (a missing section, a wrong count, a value that
// is not a finite number).
std::optional<BodyPose> ParseSourcePoseComment(const std::vector<std::string>& comments,
                                               const std::string& source);

}  // namespace gh::body
