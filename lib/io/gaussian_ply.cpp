#include "io/gaussian_ply.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include "io/error.h"
#include "io/file.h"

namespace gh::io {
namespace {

constexpr const char* kVertex = "vertex";
constexpr const char* kBindingNames[] = {"part", "bind_face", "bind_b0", "bind_b1", "bind_offset"};

std::string Field(const std::string& property) { return "element 'vertex' property '" + property + "'"; }

std::string FRestName(int i) { return "f_rest_" + std::to_string(i); }

// The SH degree whose (K − 1) × 3 f_rest count this is, or −1.
int DegreeForRestCount(int64_t count) {
    for (int d = 0; d <= 3; ++d) {
        if (count == 3 * ((d + 1) * (d + 1) - 1)) return d;
    }
    return -1;
}

bool IsLayoutName(const std::string& name) {
    static const char* kNames[] = {"x",       "y",      "z",      "nx",      "ny",      "nz",
                                   "f_dc_0",  "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
                                   "scale_2", "rot_0",  "rot_1",  "rot_2",   "rot_3"};
    for (const char* n : kNames) {
        if (name == n) return true;
    }
    for (const char* n : kBindingNames) {
        if (name == n) return true;
    }
    return name.compare(0, 7, "f_rest_") == 0;
}

// A float column that must hold only finite values: the first bad row is named.
std::vector<float> FiniteColumn(const PlyElement& v, const std::string& name, const std::string& source) {
    std::vector<float> col = v.Column<float>(name, source);
    for (size_t i = 0; i < col.size(); ++i) {
        if (!std::isfinite(col[i])) {
            throw InputError(source, Field(name),
                             "row " + std::to_string(i) + ": non-finite value " + std::to_string(col[i]));
        }
    }
    return col;
}

void CheckSize(const char* what, size_t got, int64_t expected) {
    if (static_cast<int64_t>(got) != expected) {
        throw Error(std::string("GaussianCloud: ") + what + " has " + std::to_string(got) +
                    " values, expected " + std::to_string(expected));
    }
}

}  // namespace

void GaussianCloud::Resize(int64_t n, int degree) {
    if (n < 0) throw Error("GaussianCloud::Resize: negative size " + std::to_string(n));
    if (degree < 0 || degree > 3) {
        throw Error("GaussianCloud::Resize: SH degree " + std::to_string(degree) + ", expected 0..3");
    }
    sh_degree = degree;
    const size_t un = static_cast<size_t>(n);
    means.assign(3 * un, 0.0f);
    sh.assign(un * num_sh() * 3, 0.0f);
    opacities.assign(un, 0.0f);
    log_scales.assign(3 * un, 0.0f);
    quats.assign(4 * un, 0.0f);
    for (size_t i = 0; i < un; ++i) quats[4 * i] = 1.0f;
    binding = GaussianBinding();
    extras = PlyElement(kVertex, n);
}

GaussianCloud GaussianCloudFromPly(const PlyFile& ply) {
    const std::string& source = ply.source;
    const PlyElement& v = ply.Element(kVertex);
    const int64_t n = v.count();

    // SH degree from the f_rest count; the names must then be exactly f_rest_0 … f_rest_{count−1}.
    int64_t rest_count = 0;
    for (const PlyProperty& p : v.properties()) rest_count += p.name.compare(0, 7, "f_rest_") == 0;
    const int degree = DegreeForRestCount(rest_count);
    if (degree < 0) {
        throw InputError(source, "element 'vertex'",
                         "has " + std::to_string(rest_count) +
                             " f_rest properties, expected 0, 9, 24 or 45 (SH degree 0, 1, 2 or 3)");
    }
    for (int i = 0; i < rest_count; ++i) {
        if (!v.Has(FRestName(i))) {
            throw InputError(source, Field(FRestName(i)),
                             "is missing (" + std::to_string(rest_count) +
                                 " f_rest properties must be f_rest_0..f_rest_" +
                                 std::to_string(rest_count - 1) + ")");
        }
    }

    // Every required property must exist before anything is sized by the count: an element without
    // properties may declare any count at no cost in the file, but a property's data backs its count.
    for (const char* name : {"x", "y", "z", "f_dc_0", "f_dc_1", "f_dc_2", "opacity", "scale_0", "scale_1",
                             "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) {
        if (v.Property(name, source).is_list) {
            throw InputError(source, Field(name), "is a list, expected a scalar");
        }
    }

    GaussianCloud cloud;
    cloud.Resize(n, degree);
    cloud.comments = ply.comments;
    const int k_count = cloud.num_sh();
    const size_t un = static_cast<size_t>(n);

    // Every required property is one channel: its float32 values go to dst[i * stride]. The copy runs over
    // blocks of rows so that the interleaved destination stays in cache across the ~60 channels.
    struct Channel {
        std::string name;
        const uint8_t* src;  // float32 values, native order
        std::vector<float>* dst;
        size_t stride, offset;
    };
    std::vector<Channel> channels;
    std::vector<std::vector<float>> converted;  // for properties stored as another type
    converted.reserve(64);
    auto add = [&](const std::string& name, std::vector<float>& dst, size_t stride, size_t offset) {
        const PlyProperty& p = v.Property(name, source);
        const uint8_t* src;
        if (p.type == PlyType::kFloat32 && !p.is_list) {
            src = p.data.data();
        } else {
            converted.push_back(v.Column<float>(name, source));
            src = reinterpret_cast<const uint8_t*>(converted.back().data());
        }
        channels.push_back({name, src, &dst, stride, offset});
    };
    static const char* kXyz[] = {"x", "y", "z"};
    for (int c = 0; c < 3; ++c) add(kXyz[c], cloud.means, 3, c);
    for (int c = 0; c < 3; ++c) add("f_dc_" + std::to_string(c), cloud.sh, 3 * k_count, c);
    // Disk f_rest is channel-major (index c·(K−1) + k−1); memory is coefficient-major, RGB interleaved.
    for (int c = 0; c < 3; ++c) {
        for (int k = 1; k < k_count; ++k) {
            add(FRestName(c * (k_count - 1) + k - 1), cloud.sh, 3 * k_count, 3 * k + c);
        }
    }
    add("opacity", cloud.opacities, 1, 0);
    for (int c = 0; c < 3; ++c) add("scale_" + std::to_string(c), cloud.log_scales, 3, c);
    for (int c = 0; c < 4; ++c) add("rot_" + std::to_string(c), cloud.quats, 4, c);
    constexpr size_t kBlock = 1024;
    for (size_t r0 = 0; r0 < un; r0 += kBlock) {
        const size_t r1 = std::min(un, r0 + kBlock);
        for (const Channel& ch : channels) {
            float* dst = ch.dst->data() + ch.offset;
            for (size_t i = r0; i < r1; ++i) {
                float f;
                std::memcpy(&f, ch.src + 4 * i, 4);
                if (!std::isfinite(f)) {
                    throw InputError(source, Field(ch.name),
                                     "row " + std::to_string(i) + ": non-finite value " + std::to_string(f));
                }
                dst[i * ch.stride] = f;
            }
        }
    }
    for (size_t i = 0; i < un; ++i) {
        float* q = &cloud.quats[4 * i];
        // In double so that tiny (even subnormal) components neither underflow to a zero norm nor lose bits.
        const double norm =
            std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3]);
        if (!(norm > 0.0)) {
            throw InputError(source, "element 'vertex'",
                             "row " + std::to_string(i) + ": zero quaternion (rot_0..rot_3)");
        }
        for (int c = 0; c < 4; ++c) q[c] = static_cast<float>(q[c] / norm);
    }

    // Binding extras: all five or none, so a half-bound cloud never reaches the animator.
    int present = 0;
    for (const char* name : kBindingNames) present += v.Has(name);
    if (present != 0 && present != 5) {
        for (const char* name : kBindingNames) {
            if (!v.Has(name)) {
                throw InputError(
                    source, Field(name),
                    "is missing (the binding part, bind_face, bind_b0, bind_b1, bind_offset is all or "
                    "nothing)");
            }
        }
    }
    if (present == 5) {
        cloud.binding.part = v.Column<uint8_t>("part", source);
        cloud.binding.face = v.Column<int32_t>("bind_face", source);
        cloud.binding.b0 = FiniteColumn(v, "bind_b0", source);
        cloud.binding.b1 = FiniteColumn(v, "bind_b1", source);
        cloud.binding.offset = FiniteColumn(v, "bind_offset", source);
    }

    // Everything else is carried through untouched, in file order.
    for (const PlyProperty& p : v.properties()) {
        if (!IsLayoutName(p.name)) cloud.extras.AddRaw(p);
    }
    return cloud;
}

GaussianCloud ReadGaussianPly(const std::string& path) { return GaussianCloudFromPly(ReadPly(path)); }

PlyFile GaussianCloudToPly(const GaussianCloud& cloud) {
    if (cloud.sh_degree < 0 || cloud.sh_degree > 3) {
        throw Error("GaussianCloud: SH degree " + std::to_string(cloud.sh_degree) + ", expected 0..3");
    }
    const int64_t n = cloud.size();
    const int k_count = cloud.num_sh();
    CheckSize("means", cloud.means.size(), 3 * n);
    CheckSize("sh", cloud.sh.size(), 3 * k_count * n);
    CheckSize("log_scales", cloud.log_scales.size(), 3 * n);
    CheckSize("quats", cloud.quats.size(), 4 * n);
    if (!cloud.binding.empty()) {
        CheckSize("binding.part", cloud.binding.part.size(), n);
        CheckSize("binding.face", cloud.binding.face.size(), n);
        CheckSize("binding.b0", cloud.binding.b0.size(), n);
        CheckSize("binding.b1", cloud.binding.b1.size(), n);
        CheckSize("binding.offset", cloud.binding.offset.size(), n);
    }
    if (!cloud.extras.properties().empty() && cloud.extras.count() != n) {
        throw Error("GaussianCloud: extras hold " + std::to_string(cloud.extras.count()) +
                    " rows, expected " + std::to_string(n));
    }

    PlyFile ply;
    ply.format = PlyFormat::kBinaryLittleEndian;
    ply.comments = cloud.comments;
    PlyElement& v = ply.AddElement(kVertex, n);
    // Each INRIA property is one channel gathered from src[i * stride] (null: zeros, the normals); blocks of
    // rows keep the interleaved sources in cache across the channels.
    struct Channel {
        const std::vector<float>* src;  // null: zeros (the normals)
        size_t stride, offset;
    };
    std::vector<Channel> channels;
    std::vector<PlyProperty> props;
    auto add = [&](const std::string& name, const std::vector<float>* src, size_t stride, size_t offset) {
        PlyProperty p;
        p.name = name;
        p.type = PlyType::kFloat32;
        p.data.resize(static_cast<size_t>(n) * sizeof(float));
        props.push_back(std::move(p));
        channels.push_back({src, stride, offset});
    };
    static const char* kXyz[] = {"x", "y", "z"};
    static const char* kNormals[] = {"nx", "ny", "nz"};
    for (int c = 0; c < 3; ++c) add(kXyz[c], &cloud.means, 3, c);
    for (int c = 0; c < 3; ++c) add(kNormals[c], nullptr, 0, 0);
    for (int c = 0; c < 3; ++c) add("f_dc_" + std::to_string(c), &cloud.sh, 3 * k_count, c);
    for (int c = 0; c < 3; ++c) {
        for (int k = 1; k < k_count; ++k) {
            add(FRestName(c * (k_count - 1) + k - 1), &cloud.sh, 3 * k_count, 3 * k + c);
        }
    }
    add("opacity", &cloud.opacities, 1, 0);
    for (int c = 0; c < 3; ++c) add("scale_" + std::to_string(c), &cloud.log_scales, 3, c);
    for (int c = 0; c < 4; ++c) add("rot_" + std::to_string(c), &cloud.quats, 4, c);
    const size_t un = static_cast<size_t>(n);
    constexpr size_t kBlock = 1024;
    for (size_t r0 = 0; r0 < un; r0 += kBlock) {
        const size_t r1 = std::min(un, r0 + kBlock);
        for (size_t c = 0; c < channels.size(); ++c) {
            const Channel& ch = channels[c];
            if (!ch.src) continue;  // already zero
            const float* src = ch.src->data() + ch.offset;
            uint8_t* dst = props[c].data.data();
            for (size_t i = r0; i < r1; ++i) std::memcpy(dst + 4 * i, src + i * ch.stride, 4);
        }
    }
    for (PlyProperty& p : props) v.AddRaw(std::move(p));
    if (!cloud.binding.empty()) {
        v.SetColumn("part", PlyType::kUInt8, cloud.binding.part);
        v.SetColumn("bind_face", PlyType::kInt32, cloud.binding.face);
        v.SetColumn("bind_b0", PlyType::kFloat32, cloud.binding.b0);
        v.SetColumn("bind_b1", PlyType::kFloat32, cloud.binding.b1);
        v.SetColumn("bind_offset", PlyType::kFloat32, cloud.binding.offset);
    }
    for (const PlyProperty& p : cloud.extras.properties()) {
        if (IsLayoutName(p.name)) {
            throw Error("GaussianCloud: extra property '" + p.name + "' clashes with the Gaussian layout");
        }
        v.AddRaw(p);
    }
    return ply;
}

void WriteGaussianPly(const std::string& path, const GaussianCloud& cloud) {
    PlyFile ply;
    try {
        ply = GaussianCloudToPly(cloud);
    } catch (const Error& e) {
        throw Error(path + ": " + e.what());
    }
    WritePly(path, ply);
}

}  // namespace gh::io
