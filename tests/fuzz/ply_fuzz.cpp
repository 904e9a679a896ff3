// libFuzzer harness for the PLY reader and the Gaussian layout on top of it.
//
// Any input may be rejected with a gh::Error; anything else (a crash, a sanitizer report, another exception)
// is a bug. A file that parses must also re-serialise in all three formats and parse back to the same values,
// and a Gaussian cloud read from it must survive its own write–read round trip.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "io/error.h"
#include "io/gaussian_ply.h"
#include "io/ply.h"

namespace {

using gh::io::PlyFile;
using gh::io::PlyFormat;
using gh::io::PlyProperty;
using gh::io::PlyType;

void Check(bool ok) {
    if (!ok) __builtin_trap();
}

// Values equal bit for bit, except that NaNs only need to stay NaNs (ascii does not keep payloads).
bool SameValues(const PlyProperty& a, const PlyProperty& b, bool exact) {
    if (a.data.size() != b.data.size()) return false;
    if (exact || (a.type != PlyType::kFloat32 && a.type != PlyType::kFloat64)) return a.data == b.data;
    const size_t size = a.type == PlyType::kFloat32 ? 4 : 8;
    for (size_t i = 0; i < a.data.size(); i += size) {
        double x, y;
        if (size == 4) {
            float fx, fy;
            std::memcpy(&fx, &a.data[i], 4);
            std::memcpy(&fy, &b.data[i], 4);
            x = fx;
            y = fy;
        } else {
            std::memcpy(&x, &a.data[i], 8);
            std::memcpy(&y, &b.data[i], 8);
        }
        if (std::isnan(x) && std::isnan(y)) continue;
        if (std::memcmp(&a.data[i], &b.data[i], size) != 0) return false;
    }
    return true;
}

void CheckSame(const PlyFile& a, const PlyFile& b, bool exact) {
    Check(a.comments == b.comments && a.obj_info == b.obj_info);
    Check(a.elements.size() == b.elements.size());
    for (size_t e = 0; e < a.elements.size(); ++e) {
        const auto& ea = a.elements[e];
        const auto& eb = b.elements[e];
        Check(ea.name() == eb.name() && ea.count() == eb.count());
        Check(ea.properties().size() == eb.properties().size());
        for (size_t p = 0; p < ea.properties().size(); ++p) {
            const PlyProperty& pa = ea.properties()[p];
            const PlyProperty& pb = eb.properties()[p];
            Check(pa.name == pb.name && pa.type == pb.type && pa.is_list == pb.is_list);
            Check(!pa.is_list || (pa.count_type == pb.count_type && pa.list_offsets == pb.list_offsets));
            Check(SameValues(pa, pb, exact));
        }
    }
}

void CheckGaussians(const PlyFile& ply) {
    gh::io::GaussianCloud cloud;
    try {
        cloud = gh::io::GaussianCloudFromPly(ply);
    } catch (const gh::Error&) {
        return;
    }
    const std::string bytes =
        gh::io::SerializePly(gh::io::GaussianCloudToPly(cloud), PlyFormat::kBinaryLittleEndian);
    const gh::io::GaussianCloud back =
        gh::io::GaussianCloudFromPly(gh::io::ParsePly(bytes, "fuzz-gaussians"));
    Check(back.sh_degree == cloud.sh_degree && back.size() == cloud.size());
    Check(back.means == cloud.means && back.sh == cloud.sh && back.opacities == cloud.opacities);
    Check(back.log_scales == cloud.log_scales && back.comments == cloud.comments);
    Check(back.binding.face == cloud.binding.face && back.binding.part == cloud.binding.part);
    Check(back.binding.b0 == cloud.binding.b0 && back.binding.b1 == cloud.binding.b1);
    Check(back.binding.offset == cloud.binding.offset);
    Check(back.extras.properties().size() == cloud.extras.properties().size());
    for (size_t i = 0; i < back.quats.size(); ++i) Check(std::fabs(back.quats[i] - cloud.quats[i]) <= 1e-6f);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    PlyFile ply;
    try {
        ply = gh::io::ParsePly(bytes, "fuzz");
    } catch (const gh::Error&) {
        return 0;
    }
    for (PlyFormat format :
         {PlyFormat::kBinaryLittleEndian, PlyFormat::kBinaryBigEndian, PlyFormat::kAscii}) {
        // What the reader accepted, the writer must write and the reader read back unchanged.
        const std::string out = gh::io::SerializePly(ply, format);
        const PlyFile back = gh::io::ParsePly(out, "fuzz-reserialised");
        Check(back.format == format);
        CheckSame(ply, back, format != PlyFormat::kAscii);
    }
    CheckGaussians(ply);
    return 0;
}
