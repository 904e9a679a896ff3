#include "motion/pose.h"

#include <Eigen/Geometry>

#include "motion/inventory.h"

namespace gh::motion {

Eigen::Matrix3d EulerToMatrix(const Eigen::Vector3d& e) {
    const double k = M_PI / 180.0;
    return (Eigen::AngleAxisd(e.z() * k, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(e.y() * k, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(e.x() * k, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

Eigen::Vector3d MatrixToAxisAngle(const Eigen::Matrix3d& r) {
    const Eigen::AngleAxisd aa(r);
    return aa.axis() * aa.angle();
}

Eigen::Vector3d EulerToAxisAngle(const Eigen::Vector3d& e) {
    if (e.isZero()) return Eigen::Vector3d::Zero();
    return MatrixToAxisAngle(EulerToMatrix(e));
}

template <class T>
void MirrorPose(const T* in, T* out) {
    T tmp[body::kSmplPoseDim];
    for (int j = 0; j < body::kNumSmplJoints; ++j) {
        const int m = MirrorJoint(j);
        tmp[3 * m + 0] = in[3 * j + 0];
        tmp[3 * m + 1] = -in[3 * j + 1];
        tmp[3 * m + 2] = -in[3 * j + 2];
    }
    for (int i = 0; i < body::kSmplPoseDim; ++i) out[i] = tmp[i];
}
template void MirrorPose<float>(const float*, float*);
template void MirrorPose<double>(const double*, double*);

Eigen::Matrix3d ZUpToYUp() {
    return Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

Eigen::Vector3d ZUpToYUpOrient(const Eigen::Vector3d& global_orient) {
    return MatrixToAxisAngle(ZUpToYUp() * body::AxisAngleToMatrix(global_orient));
}

}  // namespace gh::motion
