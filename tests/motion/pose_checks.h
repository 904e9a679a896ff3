// Shared by the motion tests: the shipped body model and FK of a corpus sample.
#pragma once

#include <string>

#include "body/body_model.h"
#include "motion/inventory.h"
#include "motion/synthetic.h"

namespace gh::motion::testing {

inline const body::BodyModel& Model() {
    static const body::BodyModel m = body::LoadBodyModel(std::string(GH_DATA_DIR) + "/body/anny_smpl.npz");
    return m;
}

inline const ActionInventory& Inventory() {
    static const ActionInventory inv = LoadActionInventory(std::string(GH_DATA_DIR) + "/motion/actions.json");
    return inv;
}

inline body::BodyPose ToBodyPose(const PoseSample& s, bool with_betas) {
    body::BodyPose p;
    for (int i = 0; i < body::kSmplPoseDim; ++i) p.axis_angle[i] = s.pose[i];
    if (with_betas) p.betas.assign(s.betas.begin(), s.betas.end());
    return p;
}

}  // namespace gh::motion::testing
