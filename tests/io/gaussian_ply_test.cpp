#include "io/gaussian_ply.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "io/error.h"
#include "io/file.h"
#include "io/ply.h"
#include "scratch.h"

namespace gh::io {
namespace {

namespace fs = std::filesystem;

const std::string kPlyData = std::string(GH_TEST_DATA) + "/ply";

// A seeded random cloud: unit quaternions, every SH coefficient distinct, binding optional.
GaussianCloud MakeSyntheticSplats(int64_t n, int degree, uint32_t seed, bool with_binding) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-2.0f, 2.0f);
    GaussianCloud c;
    c.Resize(n, degree);
    for (float& v : c.means) v = u(rng);
    for (float& v : c.sh) v = u(rng);
    for (float& v : c.opacities) v = u(rng);
    for (float& v : c.log_scales) v = u(rng) - 3.0f;
    for (int64_t i = 0; i < n; ++i) {
        float* q = &c.quats[4 * i];
        for (int k = 0; k < 4; ++k) q[k] = u(rng);
        q[0] += 3.0f;  // never near zero
    }
    if (with_binding) {
        for (int64_t i = 0; i < n; ++i) {
            c.binding.part.push_back(static_cast<uint8_t>(i % 6));
            c.binding.face.push_back(static_cast<int32_t>(i * 7919 - 5));
            c.binding.b0.push_back(0.25f * (i % 4));
            c.binding.b1.push_back(0.125f * (i % 3));
            c.binding.offset.push_back(u(rng) * 0.01f);
        }
    }
    c.comments = {"synthetic"};
    return c;
}

// The cloud as the reader returns it: quaternions normalised the way the reader does (in double).
GaussianCloud Normalised(GaussianCloud c) {
    for (int64_t i = 0; i < c.size(); ++i) {
        float* q = &c.quats[4 * i];
        const double norm =
            std::sqrt(double(q[0]) * q[0] + double(q[1]) * q[1] + double(q[2]) * q[2] + double(q[3]) * q[3]);
        for (int k = 0; k < 4; ++k) q[k] = static_cast<float>(q[k] / norm);
    }
    return c;
}

void ExpectSameCloud(const GaussianCloud& a, const GaussianCloud& b) {
    EXPECT_EQ(a.sh_degree, b.sh_degree);
    EXPECT_EQ(a.means, b.means);
    EXPECT_EQ(a.sh, b.sh);
    EXPECT_EQ(a.opacities, b.opacities);
    EXPECT_EQ(a.log_scales, b.log_scales);
    EXPECT_EQ(a.quats, b.quats);
    EXPECT_EQ(a.binding.part, b.binding.part);
    EXPECT_EQ(a.binding.face, b.binding.face);
    EXPECT_EQ(a.binding.b0, b.binding.b0);
    EXPECT_EQ(a.binding.b1, b.binding.b1);
    EXPECT_EQ(a.binding.offset, b.binding.offset);
    EXPECT_EQ(a.comments, b.comments);
    ASSERT_EQ(a.extras.properties().size(), b.extras.properties().size());
    for (size_t i = 0; i < a.extras.properties().size(); ++i) {
        EXPECT_EQ(a.extras.properties()[i].name, b.extras.properties()[i].name);
        EXPECT_EQ(a.extras.properties()[i].type, b.extras.properties()[i].type);
        EXPECT_EQ(a.extras.properties()[i].data, b.extras.properties()[i].data);
    }
}

struct Caught {
    std::string file, field, message;
};

template <class F>
Caught InputErrorOf(F&& f) {
    try {
        f();
    } catch (const InputError& e) {
        return {e.file(), e.field(), e.message()};
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected InputError, got: " << e.what();
        return {};
    }
    ADD_FAILURE() << "expected InputError, nothing thrown";
    return {};
}

std::vector<std::string> PropertyNames(const PlyElement& v) {
    std::vector<std::string> names;
    for (const PlyProperty& p : v.properties()) names.push_back(p.name);
    return names;
}

std::vector<std::string> InriaOrder(int degree) {
    std::vector<std::string> names = {"x", "y", "z", "nx", "ny", "nz", "f_dc_0", "f_dc_1", "f_dc_2"};
    const int rest = 3 * ((degree + 1) * (degree + 1) - 1);
    for (int i = 0; i < rest; ++i) names.push_back("f_rest_" + std::to_string(i));
    for (const char* n : {"opacity", "scale_0", "scale_1", "scale_2", "rot_0", "rot_1", "rot_2", "rot_3"}) {
        names.push_back(n);
    }
    return names;
}

// A PlyFile from a cloud with `source` set, as ReadPly would give it.
PlyFile AsRead(const GaussianCloud& c, const std::string& source = "g.ply") {
    PlyFile ply = ParsePly(SerializePly(GaussianCloudToPly(c), PlyFormat::kBinaryLittleEndian), source);
    return ply;
}

TEST(GaussianCloud, ResizeGivesZerosAndIdentityRotations) {
    GaussianCloud c = MakeSyntheticSplats(3, 1, 1, true);
    c.Resize(5, 2);
    EXPECT_EQ(c.size(), 5);
    EXPECT_EQ(c.num_sh(), 9);
    EXPECT_EQ(c.means, std::vector<float>(15, 0.0f));
    EXPECT_EQ(c.sh, std::vector<float>(5 * 9 * 3, 0.0f));
    EXPECT_EQ(c.log_scales.size(), 15u);
    for (int i = 0; i < 5; ++i) {
        EXPECT_EQ(c.quats[4 * i], 1.0f);
        EXPECT_EQ(c.quats[4 * i + 1] + c.quats[4 * i + 2] + c.quats[4 * i + 3], 0.0f);
    }
    EXPECT_TRUE(c.binding.empty());
    EXPECT_EQ(c.extras.count(), 5);
    EXPECT_TRUE(c.extras.properties().empty());
    EXPECT_THROW(c.Resize(1, 4), Error);
    EXPECT_THROW(c.Resize(-1, 0), Error);
}

TEST(GaussianPly, RoundTripsEveryDegreeInTheExactInriaOrder) {
    for (int degree = 0; degree <= 3; ++degree) {
        SCOPED_TRACE(degree);
        const GaussianCloud c = MakeSyntheticSplats(17, degree, 100 + degree, degree % 2 == 1);
        const PlyFile ply = GaussianCloudToPly(c);
        EXPECT_EQ(ply.format, PlyFormat::kBinaryLittleEndian);
        ASSERT_EQ(ply.elements.size(), 1u);
        const PlyElement& v = ply.Element("vertex");
        std::vector<std::string> want = InriaOrder(degree);
        if (degree % 2 == 1) {
            for (const char* n : {"part", "bind_face", "bind_b0", "bind_b1", "bind_offset"}) {
                want.push_back(n);
            }
        }
        EXPECT_EQ(PropertyNames(v), want);
        for (size_t i = 0; i < InriaOrder(degree).size(); ++i) {
            EXPECT_EQ(v.properties()[i].type, PlyType::kFloat32);
        }
        EXPECT_EQ(v.Column<float>("nx"), std::vector<float>(17, 0.0f));

        const GaussianCloud back = GaussianCloudFromPly(AsRead(c));
        ExpectSameCloud(Normalised(c), back);
        // Reading normalised quaternions again changes nothing beyond rounding.
        const GaussianCloud again = GaussianCloudFromPly(AsRead(back));
        for (size_t i = 0; i < back.quats.size(); ++i) EXPECT_NEAR(again.quats[i], back.quats[i], 1e-7f);
    }
}

TEST(GaussianPly, FRestIsChannelMajorOnDisk) {
    for (int degree = 1; degree <= 3; ++degree) {
        SCOPED_TRACE(degree);
        const int K = (degree + 1) * (degree + 1);
        GaussianCloud c;
        c.Resize(2, degree);
        // sh value encodes (row, coefficient, channel): 1000 n + 10 k + c.
        for (int n = 0; n < 2; ++n) {
            for (int k = 0; k < K; ++k) {
                for (int ch = 0; ch < 3; ++ch) c.sh[(n * K + k) * 3 + ch] = 1000.0f * n + 10.0f * k + ch;
            }
        }
        const PlyFile ply = GaussianCloudToPly(c);
        const PlyElement& v = ply.Element("vertex");
        for (int ch = 0; ch < 3; ++ch) {
            EXPECT_EQ(v.Column<float>("f_dc_" + std::to_string(ch)),
                      (std::vector<float>{float(ch), 1000.0f + ch}));
            for (int k = 1; k < K; ++k) {
                // Disk index: all R coefficients 1..K−1, then G, then B.
                const std::string name = "f_rest_" + std::to_string(ch * (K - 1) + k - 1);
                EXPECT_EQ(v.Column<float>(name),
                          (std::vector<float>{10.0f * k + ch, 1000.0f + 10.0f * k + ch}))
                    << name;
            }
        }
        EXPECT_EQ(GaussianCloudFromPly(AsRead(c)).sh, c.sh);
    }
    // Degree 1 by hand: f_rest_0..2 are R of coefficients 1..3, f_rest_3 is G of coefficient 1.
    GaussianCloud c;
    c.Resize(1, 1);
    c.sh[1 * 3 + 1] = 7.0f;  // k = 1, G
    c.sh[3 * 3 + 0] = 5.0f;  // k = 3, R
    const PlyFile ply = GaussianCloudToPly(c);
    const PlyElement& v = ply.Element("vertex");
    EXPECT_EQ(v.Column<float>("f_rest_3")[0], 7.0f);
    EXPECT_EQ(v.Column<float>("f_rest_2")[0], 5.0f);
}

TEST(GaussianPly, ReadsAsciiAndBigEndianToo) {
    const GaussianCloud c = MakeSyntheticSplats(9, 3, 5, true);
    const PlyFile ply = GaussianCloudToPly(c);
    for (PlyFormat format : {PlyFormat::kAscii, PlyFormat::kBinaryBigEndian}) {
        ExpectSameCloud(Normalised(c), GaussianCloudFromPly(ParsePly(SerializePly(ply, format), "g.ply")));
    }
}

TEST(GaussianPly, ShuffledFixtureFromPlyfile) {
    std::ifstream in(kPlyData + "/expected.json");
    const nlohmann::json want = nlohmann::json::parse(in)["gauss_deg1_shuffled"];
    const GaussianCloud c = ReadGaussianPly(kPlyData + "/gauss_deg1_shuffled.ply");
    EXPECT_EQ(c.sh_degree, 1);
    EXPECT_EQ(c.size(), want["count"].get<int64_t>());
    auto floats = [](const nlohmann::json& j) {
        std::vector<float> out;
        for (const auto& x : j) out.push_back(static_cast<float>(x.get<double>()));
        return out;
    };
    EXPECT_EQ(c.means, floats(want["means"]));
    EXPECT_EQ(c.sh, floats(want["sh"]));
    EXPECT_EQ(c.opacities, floats(want["opacities"]));
    EXPECT_EQ(c.log_scales, floats(want["log_scales"]));
    const std::vector<float> quats = floats(want["quats"]);
    ASSERT_EQ(c.quats.size(), quats.size());
    for (size_t i = 0; i < quats.size(); ++i) EXPECT_NEAR(c.quats[i], quats[i], 1e-7f) << i;
    // Row 1's quaternion (0, 3, 4, 0) on disk.
    EXPECT_FLOAT_EQ(c.quats[5], 0.6f);
    EXPECT_FLOAT_EQ(c.quats[6], 0.8f);
    // Known values of the channel-major conversion: row 2, coefficient 2, G ← f_rest_{1·3 + 1} = 2 + 5/100.
    EXPECT_EQ(c.sh[(2 * 4 + 2) * 3 + 1], 2.05f);
    const nlohmann::json& disk = want["disk"];
    std::vector<uint8_t> part;
    for (const auto& x : disk["part"]) part.push_back(x.get<uint8_t>());
    EXPECT_EQ(c.binding.part, part);
    EXPECT_EQ(c.binding.face, disk["bind_face"].get<std::vector<int32_t>>());
    EXPECT_EQ(c.binding.b0, floats(disk["bind_b0"]));
    EXPECT_EQ(c.binding.b1, floats(disk["bind_b1"]));
    EXPECT_EQ(c.binding.offset, floats(disk["bind_offset"]));
    // Unknown properties kept in file order with their types; normals dropped.
    EXPECT_EQ(c.extras.name(), "vertex");
    EXPECT_EQ(c.extras.count(), c.size());
    EXPECT_EQ(PropertyNames(c.extras), want["extras"].get<std::vector<std::string>>());
    EXPECT_EQ(c.extras.Property("segment_id").type, PlyType::kUInt16);
    EXPECT_EQ(c.extras.Column<int>("segment_id"), disk["segment_id"].get<std::vector<int>>());
    EXPECT_EQ(c.extras.Column<float>("confidence"), floats(disk["confidence"]));
    EXPECT_EQ(c.comments, want["comments"].get<std::vector<std::string>>());

    // Written back: INRIA order, binding, then the extras; normals zero.
    const PlyFile ply = GaussianCloudToPly(c);
    const PlyElement& v = ply.Element("vertex");
    std::vector<std::string> order = InriaOrder(1);
    for (const char* n :
         {"part", "bind_face", "bind_b0", "bind_b1", "bind_offset", "confidence", "segment_id"}) {
        order.push_back(n);
    }
    EXPECT_EQ(PropertyNames(v), order);
    EXPECT_EQ(v.Property("part").type, PlyType::kUInt8);
    EXPECT_EQ(v.Property("bind_face").type, PlyType::kInt32);
    EXPECT_EQ(v.Column<float>("ny"), std::vector<float>(4, 0.0f));
    for (const std::string name : {"x", "f_rest_7", "opacity", "scale_2"}) {
        const std::vector<float> disk_values = floats(disk[name]);
        EXPECT_EQ(v.Column<float>(name), disk_values) << name;
    }
}

TEST(GaussianPly, ExtrasSurviveBitForBit) {
    GaussianCloud c = MakeSyntheticSplats(3, 0, 9, false);
    std::vector<uint8_t> bits = {0x01, 0x00, 0xa0, 0x7f, 0xff, 0xff, 0xff, 0xff, 0x00, 0x00, 0x80, 0x80};
    PlyProperty nan_payloads;
    nan_payloads.name = "weird";
    nan_payloads.type = PlyType::kFloat32;
    nan_payloads.data = bits;
    c.extras.AddRaw(nan_payloads);
    c.extras.SetColumn<int>("label", PlyType::kInt16, {-1, 2, 30000});
    c.extras.SetListColumn("neighbours", PlyType::kUInt8, PlyType::kInt32, {{1, 2}, {}, {0}});
    for (PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kBinaryBigEndian}) {
        const GaussianCloud back =
            GaussianCloudFromPly(ParsePly(SerializePly(GaussianCloudToPly(c), format), "g.ply"));
        ASSERT_EQ(PropertyNames(back.extras), (std::vector<std::string>{"weird", "label", "neighbours"}));
        EXPECT_EQ(back.extras.Property("weird").data, bits);
        EXPECT_EQ(back.extras.Column<int>("label"), (std::vector<int>{-1, 2, 30000}));
        EXPECT_EQ(back.extras.ListColumn("neighbours"), (std::vector<std::vector<int64_t>>{{1, 2}, {}, {0}}));
    }
    // An extra named like a layout property cannot be written.
    GaussianCloud clash = MakeSyntheticSplats(3, 0, 9, false);
    clash.extras.SetColumn<float>("opacity", PlyType::kFloat32, {1, 2, 3});
    EXPECT_THROW(GaussianCloudToPly(clash), Error);
}

TEST(GaussianPly, QuaternionsAreNormalisedAndZeroIsRejected) {
    GaussianCloud c;
    c.Resize(3, 0);
    const float q[] = {2, 0, 0, 0, 0, 3, 4, 0, 1e-30f, 0, 0, 1e-30f};
    std::copy(q, q + 12, c.quats.begin());
    const GaussianCloud back = GaussianCloudFromPly(AsRead(c));
    EXPECT_EQ(back.quats[0], 1.0f);
    EXPECT_FLOAT_EQ(back.quats[5], 0.6f);
    EXPECT_FLOAT_EQ(back.quats[6], 0.8f);
    EXPECT_FLOAT_EQ(back.quats[8], std::sqrt(0.5f));  // tiny components do not underflow to a zero norm
    for (int i = 0; i < 3; ++i) {
        double norm = 0;
        for (int k = 0; k < 4; ++k) norm += double(back.quats[4 * i + k]) * back.quats[4 * i + k];
        EXPECT_NEAR(norm, 1.0, 1e-6);
    }
    c.quats[8] = c.quats[11] = 0.0f;
    const Caught e = InputErrorOf([&] { GaussianCloudFromPly(AsRead(c, "zero.ply")); });
    EXPECT_EQ(e.file, "zero.ply");
    EXPECT_NE(e.message.find("row 2: zero quaternion"), std::string::npos) << e.message;
}

TEST(GaussianPly, NonFiniteValuesAreRejectedWithPropertyAndRow) {
    const GaussianCloud base = MakeSyntheticSplats(6, 1, 3, true);
    const PlyFile good = AsRead(base);
    std::vector<std::string> names = InriaOrder(1);
    for (const char* n : {"bind_b0", "bind_b1", "bind_offset"}) names.push_back(n);
    for (const std::string& name : names) {
        if (name[0] == 'n') continue;  // normals are ignored on read
        for (float bad : {std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::infinity()}) {
            SCOPED_TRACE(name);
            PlyFile ply = good;
            PlyElement& v = ply.Element("vertex");
            std::vector<float> col = v.Column<float>(name);
            col[4] = bad;
            v.SetColumn(name, PlyType::kFloat32, col);
            const Caught e = InputErrorOf([&] { GaussianCloudFromPly(ply); });
            EXPECT_EQ(e.file, "g.ply");
            EXPECT_EQ(e.field, "element 'vertex' property '" + name + "'");
            EXPECT_NE(e.message.find("row 4: non-finite value"), std::string::npos) << e.message;
        }
    }
}

TEST(GaussianPly, WrongFRestCountIsRejected) {
    const PlyFile good = AsRead(MakeSyntheticSplats(2, 1, 3, false));
    for (int keep : {1, 3, 8, 10}) {
        SCOPED_TRACE(keep);
        PlyFile ply = good;
        PlyElement& v = ply.Element("vertex");
        for (int i = keep; i < 9; ++i) v.Remove("f_rest_" + std::to_string(i));
        for (int i = 9; i < keep; ++i) {
            v.SetColumn<float>("f_rest_" + std::to_string(i), PlyType::kFloat32, {0, 0});
        }
        const Caught e = InputErrorOf([&] { GaussianCloudFromPly(ply); });
        EXPECT_EQ(e.file, "g.ply");
        EXPECT_NE(e.message.find(std::to_string(keep) + " f_rest properties"), std::string::npos)
            << e.message;
    }
    // Nine properties, but not f_rest_0..8.
    PlyFile gap = good;
    gap.Element("vertex").Remove("f_rest_4");
    gap.Element("vertex").SetColumn<float>("f_rest_9", PlyType::kFloat32, {0, 0});
    const Caught e = InputErrorOf([&] { GaussianCloudFromPly(gap); });
    EXPECT_EQ(e.field, "element 'vertex' property 'f_rest_4'");
}

TEST(GaussianPly, NormalsAreOptionalAndBindingIsAllOrNothing) {
    PlyFile ply = AsRead(MakeSyntheticSplats(4, 2, 8, true));
    for (const char* n : {"nx", "ny", "nz"}) ply.Element("vertex").Remove(n);
    const GaussianCloud c = GaussianCloudFromPly(ply);
    EXPECT_EQ(c.size(), 4);
    EXPECT_FALSE(c.binding.empty());
    EXPECT_TRUE(GaussianCloudToPly(c).Element("vertex").Has("nx"));

    for (const char* missing : {"part", "bind_face", "bind_b0", "bind_b1", "bind_offset"}) {
        PlyFile partial = ply;
        partial.Element("vertex").Remove(missing);
        const Caught e = InputErrorOf([&] { GaussianCloudFromPly(partial); });
        EXPECT_EQ(e.field, std::string("element 'vertex' property '") + missing + "'");
        EXPECT_NE(e.message.find("is missing"), std::string::npos);
    }
    // part must fit a uchar, bind_face an int, whatever the stored type.
    PlyFile wide = ply;
    wide.Element("vertex").SetColumn<int>("part", PlyType::kInt32, {0, 1, 256, 2});
    EXPECT_EQ(InputErrorOf([&] { GaussianCloudFromPly(wide); }).field, "element 'vertex' property 'part'");
}

TEST(GaussianPly, MissingPiecesAreNamed) {
    PlyFile no_vertex;
    no_vertex.source = "e.ply";
    no_vertex.AddElement("face", 0);
    Caught e = InputErrorOf([&] { GaussianCloudFromPly(no_vertex); });
    EXPECT_EQ(e.file, "e.ply");
    EXPECT_EQ(e.field, "element 'vertex'");
    PlyFile no_opacity = AsRead(MakeSyntheticSplats(2, 0, 1, false));
    no_opacity.Element("vertex").Remove("opacity");
    e = InputErrorOf([&] { GaussianCloudFromPly(no_opacity); });
    EXPECT_EQ(e.field, "element 'vertex' property 'opacity'");
    EXPECT_EQ(e.message, "is missing");
}

TEST(GaussianPly, EmptyCloudRoundTrips) {
    for (int degree = 0; degree <= 3; ++degree) {
        const GaussianCloud c = MakeSyntheticSplats(0, degree, 1, false);
        const GaussianCloud back = GaussianCloudFromPly(AsRead(c));
        EXPECT_EQ(back.size(), 0);
        EXPECT_EQ(back.sh_degree, degree);  // from the f_rest count, even with no rows
    }
}

TEST(GaussianPly, HugeCountWithoutPropertiesFailsBeforeAllocating) {
    // No property means no bytes per row, so the count costs nothing in the file; it must not size the cloud.
    const PlyFile ply = ParsePly(
        "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nend_header\n", "huge.ply");
    const Caught e = InputErrorOf([&] { GaussianCloudFromPly(ply); });
    EXPECT_EQ(e.field, "element 'vertex' property 'x'");
    EXPECT_EQ(e.message, "is missing");
}

TEST(GaussianPly, WriterRejectsInconsistentClouds) {
    GaussianCloud c = MakeSyntheticSplats(3, 1, 2, true);
    GaussianCloud bad = c;
    bad.sh.pop_back();
    EXPECT_THROW(GaussianCloudToPly(bad), Error);
    bad = c;
    bad.binding.offset.pop_back();
    EXPECT_THROW(GaussianCloudToPly(bad), Error);
    bad = c;
    bad.sh_degree = 4;
    EXPECT_THROW(GaussianCloudToPly(bad), Error);
    bad = c;
    bad.extras = PlyElement("vertex", 2);
    bad.extras.SetColumn<float>("e", PlyType::kFloat32, {1, 2});
    EXPECT_THROW(GaussianCloudToPly(bad), Error);
}

TEST(GaussianPly, FileRoundTrip) {
    const fs::path dir = gh::test::ScratchDir("io_gaussian_ply");
    fs::create_directories(dir);
    const std::string path = (dir / "g.ply").string();
    const GaussianCloud c = MakeSyntheticSplats(50, 3, 4, true);
    WriteGaussianPly(path, c);
    ExpectSameCloud(Normalised(c), ReadGaussianPly(path));
    // 62 float32 + uchar + int + 3 floats per row.
    EXPECT_EQ(fs::file_size(path) - ReadFileBytes(path).find("end_header\n") - 11,
              50u * (62 * 4 + 1 + 4 + 12));
    fs::remove_all(dir);
}

}  // namespace
}  // namespace gh::io
