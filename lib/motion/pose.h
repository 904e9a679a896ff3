// Pose helpers of the corpus: Euler ↔ axis-angle in the inventory's convention and the left/right mirror.
#pragma once

#include <Eigen/Core>
#include <array>

#include "body/body_model.h"

namespace gh::motion {

using Pose72 = std::array<double, body::kSmplPoseDim>;

// R = Rz(z)·Ry(y)·Rx(x), angles in degrees.
Eigen::Matrix3d EulerToMatrix(const Eigen::Vector3d& euler_deg);
Eigen::Vector3d EulerToAxisAngle(const Eigen::Vector3d& euler_deg);
Eigen::Vector3d MatrixToAxisAngle(const Eigen::Matrix3d& rotation);

// Mirror across the body's sagittal plane (X → −X): M·R·M with M = diag(−1, 1, 1), i.e. an axis-angle
// (x, y, z) becomes (x, −y, −z) and Euler angles (a, b, c) become (a, −b, −c).
inline Eigen::Vector3d MirrorRotation(const Eigen::Vector3d& v) { return {v.x(), -v.y(), -v.z()}; }

// Swaps the left and right joints and mirrors every rotation (global orient included). Exact: only moves and
// negations, so MirrorPose(MirrorPose(p)) == p bit for bit.
template <class T>
void MirrorPose(const T* in, T* out);
// A translation mirrors as x → −x.
inline Eigen::Vector3d MirrorTranslation(const Eigen::Vector3d& t) { return {-t.x(), t.y(), t.z()}; }

// AMASS is Z-up: rotate −90° about X to the Y-up world (DESIGN §3). The global orient is pre-multiplied by
// that rotation and the translation rotated (x, y, z) → (x, z, −y).
Eigen::Matrix3d ZUpToYUp();
Eigen::Vector3d ZUpToYUpOrient(const Eigen::Vector3d& global_orient);

}  // namespace gh::motion
