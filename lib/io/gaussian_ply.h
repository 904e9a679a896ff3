// The INRIA 3DGS PLY layout (DESIGN.md §2) and the project's binding extras.
//
// On disk: one `vertex` element, float32 `x y z nx ny nz f_dc_0..2 f_rest_0.. opacity scale_0..2 rot_0..3`
// (f_rest channel-major: all R coefficients 1…K−1, then G, then B), then optional binding extras
// `part` (uchar), `bind_face` (int), `bind_b0 bind_b1 bind_offset` (float), then any other properties.
// In memory: stored parameterisation (opacity logits, log scales, unnormalised-on-disk quaternions w,x,y,z
// normalised on read), SH coefficient-major with RGB interleaved, the layout the renderer uses.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "io/ply.h"

namespace gh::io {

constexpr double kShC0 = 0.28209479177387814;

// Where each Gaussian sits on the body: face id + barycentrics (b2 = 1 − b0 − b1) + offset along the face
// normal, and the body part (P order). Either empty or sized N.
struct GaussianBinding {
    std::vector<uint8_t> part;
    std::vector<int32_t> face;
    std::vector<float> b0, b1, offset;

    bool empty() const { return face.empty(); }
};

struct GaussianCloud {
    int sh_degree = 0;              // 0..3; K = (sh_degree + 1)²
    std::vector<float> means;       // N×3
    std::vector<float> sh;          // N×K×3: sh[(n*K + k)*3 + c], k = 0 is the DC term (f_dc)
    std::vector<float> opacities;   // N, logits
    std::vector<float> log_scales;  // N×3
    std::vector<float> quats;       // N×4, w,x,y,z
    GaussianBinding binding;
    PlyElement extras;  // any further vertex properties, carried through a round trip
    std::vector<std::string> comments;

    int64_t size() const { return static_cast<int64_t>(opacities.size()); }
    int num_sh() const { return (sh_degree + 1) * (sh_degree + 1); }
    // Resizes every array for n Gaussians (binding left empty) with zeros and identity rotations.
    void Resize(int64_t n, int sh_degree);
};

// Reads the layout from any PLY (any property order, ascii or big-endian, unknown extras kept in `extras`).
// Infers the SH degree from the f_rest count (0/9/24/45). Rejects non-finite values, a wrong f_rest count and
// a zero quaternion with an InputError naming the file, the property and the first bad row.
GaussianCloud GaussianCloudFromPly(const PlyFile& ply);
GaussianCloud ReadGaussianPly(const std::string& path);  // "-" = stdin
// Builds the PLY in the exact INRIA order (normals zero), binding extras, then `extras`.
PlyFile GaussianCloudToPly(const GaussianCloud& cloud);
void WriteGaussianPly(const std::string& path, const GaussianCloud& cloud);  // binary_little_endian, atomic

}  // namespace gh::io
