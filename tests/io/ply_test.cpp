#include "io/ply.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "io/error.h"
#include "io/file.h"
#include "scratch.h"

namespace gh::io {
namespace {

namespace fs = std::filesystem;

const std::string kPlyData = std::string(GH_TEST_DATA) + "/ply";

nlohmann::json Expected() {
    std::ifstream in(kPlyData + "/expected.json");
    return nlohmann::json::parse(in);
}

constexpr PlyFormat kAllFormats[] = {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian,
                                     PlyFormat::kBinaryBigEndian};

struct Caught {
    std::string file, field, message, what;
};

// The InputError `f` throws; fails the test when it throws nothing or something else.
template <class F>
Caught InputErrorOf(F&& f) {
    try {
        f();
    } catch (const InputError& e) {
        return {e.file(), e.field(), e.message(), e.what()};
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected InputError, got: " << e.what();
        return {};
    }
    ADD_FAILURE() << "expected InputError, nothing thrown";
    return {};
}

// Checks the parts separately, so the test does not depend on how what() joins them.
void ExpectError(const Caught& e, const std::string& file, const std::string& field,
                 const std::string& message) {
    EXPECT_EQ(e.file, file) << e.what;
    EXPECT_EQ(e.field, field) << e.what;
    EXPECT_NE(e.message.find(message), std::string::npos)
        << "message '" << e.message << "' lacks '" << message << "'";
}

float FloatFromBits(uint32_t bits) {
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}

uint32_t BitsOf(float f) {
    uint32_t bits;
    std::memcpy(&bits, &f, 4);
    return bits;
}

// A list property of floating-point values (SetListColumn takes integers), built raw.
template <class T>
PlyProperty FloatList(const std::string& name, PlyType count_type, const std::vector<std::vector<T>>& rows) {
    PlyProperty p;
    p.name = name;
    p.is_list = true;
    p.count_type = count_type;
    p.type = sizeof(T) == 4 ? PlyType::kFloat32 : PlyType::kFloat64;
    p.list_offsets.push_back(0);
    for (const std::vector<T>& row : rows) {
        for (T v : row) {
            p.data.resize(p.data.size() + sizeof(T));
            std::memcpy(p.data.data() + p.data.size() - sizeof(T), &v, sizeof(T));
        }
        p.list_offsets.push_back(p.list_offsets.back() + static_cast<int64_t>(row.size()));
    }
    return p;
}

// A file with every scalar type (extremes included) and two list properties, built in code.
PlyFile MakeEveryTypeFile() {
    PlyFile ply;
    ply.comments = {"every type", "  leading blanks kept"};
    ply.obj_info = {"made in ply_test"};
    PlyElement& v = ply.AddElement("vertex", 4);
    v.SetColumn<int64_t>("i8", PlyType::kInt8, {-128, 127, 0, -1});
    v.SetColumn<int64_t>("u8", PlyType::kUInt8, {0, 255, 1, 128});
    v.SetColumn<int64_t>("i16", PlyType::kInt16, {-32768, 32767, 0, -2});
    v.SetColumn<int64_t>("u16", PlyType::kUInt16, {0, 65535, 3, 40000});
    v.SetColumn<int64_t>("i32", PlyType::kInt32, {-2147483648LL, 2147483647, 0, -5});
    v.SetColumn<int64_t>("u32", PlyType::kUInt32, {0, 4294967295LL, 6, 3000000000LL});
    v.SetColumn<float>("f32", PlyType::kFloat32,
                       {0.1f, -std::numeric_limits<float>::max(), std::numeric_limits<float>::denorm_min(),
                        std::numeric_limits<float>::infinity()});
    v.SetColumn<double>(
        "f64", PlyType::kFloat64,
        {0.1, std::numeric_limits<double>::max(), -std::numeric_limits<double>::denorm_min(), -0.0});
    PlyElement& f = ply.AddElement("face", 3);
    f.SetListColumn("vertex_indices", PlyType::kUInt8, PlyType::kInt32, {{0, 1, 2}, {}, {3, 2, 1, 0}});
    f.AddRaw(FloatList<double>("tex", PlyType::kInt32, {{0.5, 0.25}, {1}, {}}));
    return ply;
}

void ExpectSameData(const PlyFile& a, const PlyFile& b) {
    ASSERT_EQ(a.elements.size(), b.elements.size());
    for (size_t e = 0; e < a.elements.size(); ++e) {
        const PlyElement& ea = a.elements[e];
        const PlyElement& eb = b.elements[e];
        EXPECT_EQ(ea.name(), eb.name());
        EXPECT_EQ(ea.count(), eb.count());
        ASSERT_EQ(ea.properties().size(), eb.properties().size()) << ea.name();
        for (size_t p = 0; p < ea.properties().size(); ++p) {
            const PlyProperty& pa = ea.properties()[p];
            const PlyProperty& pb = eb.properties()[p];
            EXPECT_EQ(pa.name, pb.name);
            EXPECT_EQ(pa.type, pb.type) << pa.name;
            EXPECT_EQ(pa.is_list, pb.is_list) << pa.name;
            if (pa.is_list) {
                EXPECT_EQ(pa.count_type, pb.count_type) << pa.name;
            }
            EXPECT_EQ(pa.data, pb.data) << pa.name;
            EXPECT_EQ(pa.list_offsets, pb.list_offsets) << pa.name;
        }
    }
}

TEST(PlyTypes, SizesAndCanonicalNames) {
    EXPECT_EQ(PlyTypeSize(PlyType::kInt8), 1);
    EXPECT_EQ(PlyTypeSize(PlyType::kUInt16), 2);
    EXPECT_EQ(PlyTypeSize(PlyType::kFloat32), 4);
    EXPECT_EQ(PlyTypeSize(PlyType::kFloat64), 8);
    EXPECT_EQ(PlyTypeName(PlyType::kInt8), "char");
    EXPECT_EQ(PlyTypeName(PlyType::kUInt8), "uchar");
    EXPECT_EQ(PlyTypeName(PlyType::kInt16), "short");
    EXPECT_EQ(PlyTypeName(PlyType::kUInt16), "ushort");
    EXPECT_EQ(PlyTypeName(PlyType::kInt32), "int");
    EXPECT_EQ(PlyTypeName(PlyType::kUInt32), "uint");
    EXPECT_EQ(PlyTypeName(PlyType::kFloat32), "float");
    EXPECT_EQ(PlyTypeName(PlyType::kFloat64), "double");
}

TEST(PlyRoundTrip, EveryTypeInEveryFormat) {
    const PlyFile ply = MakeEveryTypeFile();
    for (PlyFormat format : kAllFormats) {
        SCOPED_TRACE(static_cast<int>(format));
        const std::string bytes = SerializePly(ply, format);
        const PlyFile back = ParsePly(bytes, "mem.ply");
        EXPECT_EQ(back.format, format);
        EXPECT_EQ(back.comments, ply.comments);
        EXPECT_EQ(back.obj_info, ply.obj_info);
        EXPECT_EQ(back.source, "mem.ply");
        // Every value comes back bit for bit, ascii included (round-trip precision, -0 and subnormals kept).
        ExpectSameData(ply, back);
        EXPECT_EQ(SerializePly(back, format), bytes);
        EXPECT_EQ(back.Element("face").ListColumn("vertex_indices"),
                  (std::vector<std::vector<int64_t>>{{0, 1, 2}, {}, {3, 2, 1, 0}}));
    }
}

TEST(PlyRoundTrip, BinaryOrdersDifferOnlyInByteOrder) {
    const PlyFile ply = MakeEveryTypeFile();
    const std::string le = SerializePly(ply, PlyFormat::kBinaryLittleEndian);
    const std::string be = SerializePly(ply, PlyFormat::kBinaryBigEndian);
    EXPECT_EQ(le.find("ply\nformat binary_little_endian 1.0\n"), 0u);
    EXPECT_EQ(be.find("ply\nformat binary_big_endian 1.0\n"), 0u);
    const std::string le_body = le.substr(le.find("end_header\n") + 11);
    const std::string be_body = be.substr(be.find("end_header\n") + 11);
    ASSERT_EQ(le_body.size(), be_body.size());
    // Vertex row 0: int8 −128 (0x80), uint8 0, int16 −32768 → LE 00 80, BE 80 00; uint16 0; int32 −2³¹.
    EXPECT_EQ(static_cast<uint8_t>(le_body[0]), 0x80);
    EXPECT_EQ(static_cast<uint8_t>(be_body[0]), 0x80);
    EXPECT_EQ(static_cast<uint8_t>(le_body[2]), 0x00);
    EXPECT_EQ(static_cast<uint8_t>(le_body[3]), 0x80);
    EXPECT_EQ(static_cast<uint8_t>(be_body[2]), 0x80);
    EXPECT_EQ(static_cast<uint8_t>(be_body[3]), 0x00);
    EXPECT_EQ(static_cast<uint8_t>(le_body[9]), 0x80);
    EXPECT_EQ(static_cast<uint8_t>(be_body[6]), 0x80);
}

TEST(PlyRoundTrip, AsciiFloatsUseRoundTripPrecision) {
    PlyFile ply;
    PlyElement& v = ply.AddElement("vertex", 1);
    v.SetColumn<float>("f", PlyType::kFloat32, {0.1f});
    v.SetColumn<double>("d", PlyType::kFloat64, {0.1});
    const std::string text = SerializePly(ply, PlyFormat::kAscii);
    EXPECT_NE(text.find("property float f\nproperty double d\n"), std::string::npos);
    EXPECT_NE(text.find("end_header\n0.100000001 0.10000000000000001\n"), std::string::npos) << text;
}

TEST(PlyRoundTrip, NanPayloadsSurviveBinary) {
    PlyFile ply;
    PlyElement& v = ply.AddElement("vertex", 2);
    v.SetColumn<float>("weird", PlyType::kFloat32, {FloatFromBits(0x7fc12345u), FloatFromBits(0xffa00001u)});
    for (PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kBinaryBigEndian}) {
        const PlyFile back = ParsePly(SerializePly(ply, format), "mem");
        const std::vector<float> w = back.Element("vertex").Column<float>("weird");
        EXPECT_EQ(BitsOf(w[0]), 0x7fc12345u);
        EXPECT_EQ(BitsOf(w[1]), 0xffa00001u);
    }
    // Ascii keeps NaN-ness (not the payload).
    const PlyFile back = ParsePly(SerializePly(ply, PlyFormat::kAscii), "mem");
    for (float f : back.Element("vertex").Column<float>("weird")) EXPECT_TRUE(std::isnan(f));
}

TEST(PlyRoundTrip, FileOnDisk) {
    const fs::path dir = gh::test::ScratchDir("io_ply");
    fs::create_directories(dir);
    const std::string path = (dir / "every.ply").string();
    const PlyFile ply = MakeEveryTypeFile();
    WritePly(path, ply, PlyFormat::kBinaryBigEndian);
    const PlyFile back = ReadPly(path);
    EXPECT_EQ(back.format, PlyFormat::kBinaryBigEndian);
    EXPECT_EQ(back.source, path);
    ExpectSameData(ply, back);
    fs::remove_all(dir);
}

TEST(PlyRoundTrip, EmptyElementsAndElementsWithoutProperties) {
    PlyFile ply;
    ply.AddElement("vertex", 0).SetColumn<float>("x", PlyType::kFloat32, {});
    ply.AddElement("face", 0).SetListColumn("vertex_indices", PlyType::kUInt8, PlyType::kInt32, {});
    ply.AddElement("marker", 1000000000000);  // no properties: rows of zero bytes, nothing to store
    for (PlyFormat format : kAllFormats) {
        const PlyFile back = ParsePly(SerializePly(ply, format), "mem");
        ExpectSameData(ply, back);
        EXPECT_EQ(back.Element("marker").count(), 1000000000000);
    }
}

// ---- Fixtures written by plyfile --------------------------------------------------------------------------

void CheckMeshAgainstJson(const PlyFile& ply, const nlohmann::json& want) {
    EXPECT_EQ(ply.comments, want["comments"].get<std::vector<std::string>>());
    EXPECT_EQ(ply.obj_info, want["obj_info"].get<std::vector<std::string>>());
    const PlyElement& v = ply.Element("vertex");
    ASSERT_EQ(v.count(), 5);
    const std::map<std::string, PlyType> types = {{"f4", PlyType::kFloat32}, {"f8", PlyType::kFloat64},
                                                  {"u1", PlyType::kUInt8},   {"i1", PlyType::kInt8},
                                                  {"u2", PlyType::kUInt16},  {"i2", PlyType::kInt16},
                                                  {"u4", PlyType::kUInt32},  {"i4", PlyType::kInt32}};
    std::vector<std::string> order;
    for (const PlyProperty& p : v.properties()) order.push_back(p.name);
    EXPECT_EQ(order, (std::vector<std::string>{"x", "y", "z", "red", "green", "blue", "quality", "id",
                                               "flags", "level", "tag", "serial"}));
    for (auto& [name, values] : want["vertex"].items()) {
        SCOPED_TRACE(name);
        const PlyType type = types.at(want["vertex_types"][name].get<std::string>());
        EXPECT_EQ(v.Property(name).type, type);
        if (type == PlyType::kFloat32) {
            const std::vector<float> col = v.Column<float>(name);
            for (size_t i = 0; i < col.size(); ++i) {
                EXPECT_EQ(col[i], static_cast<float>(values[i].get<double>()));
            }
        } else if (type == PlyType::kFloat64) {
            EXPECT_EQ(v.Column<double>(name), values.get<std::vector<double>>());
        } else {
            EXPECT_EQ(v.Column<int64_t>(name), values.get<std::vector<int64_t>>());
        }
    }
    const PlyElement& f = ply.Element("face");
    EXPECT_EQ(f.Property("vertex_indices").count_type, PlyType::kUInt8);
    EXPECT_EQ(f.Property("vertex_indices").type, PlyType::kInt32);
    EXPECT_EQ(f.Property("weights").count_type, PlyType::kUInt16);
    EXPECT_EQ(f.Property("weights").type, PlyType::kFloat64);
    EXPECT_EQ(f.ListColumn("vertex_indices"),
              want["face"]["vertex_indices"].get<std::vector<std::vector<int64_t>>>());
    // Weights are 0.5 / 0.125, integral only after scaling: check the raw doubles.
    const PlyProperty& w = f.Property("weights");
    const auto want_w = want["face"]["weights"].get<std::vector<std::vector<double>>>();
    ASSERT_EQ(w.list_offsets.size(), want_w.size() + 1);
    for (size_t r = 0; r < want_w.size(); ++r) {
        ASSERT_EQ(w.list_offsets[r + 1] - w.list_offsets[r], static_cast<int64_t>(want_w[r].size()));
        for (size_t i = 0; i < want_w[r].size(); ++i) {
            double d;
            std::memcpy(&d, w.data.data() + (w.list_offsets[r] + i) * 8, 8);
            EXPECT_EQ(d, want_w[r][i]);
        }
    }
}

TEST(PlyFixtures, ThreeFormatsMatchTheJson) {
    const nlohmann::json want = Expected()["mesh"];
    const std::pair<const char*, PlyFormat> files[] = {{"mesh_le.ply", PlyFormat::kBinaryLittleEndian},
                                                       {"mesh_be.ply", PlyFormat::kBinaryBigEndian},
                                                       {"mesh_ascii.ply", PlyFormat::kAscii}};
    const PlyFile le = ReadPly(kPlyData + "/mesh_le.ply");
    for (const auto& [name, format] : files) {
        SCOPED_TRACE(name);
        const PlyFile ply = ReadPly(kPlyData + "/" + name);
        EXPECT_EQ(ply.format, format);
        CheckMeshAgainstJson(ply, want);
        ExpectSameData(le, ply);
    }
}

TEST(PlyFixtures, BinaryFilesReserialiseByteForByte) {
    // plyfile and our writer agree on the header spelling, so a binary re-write is the identical file.
    for (const char* name : {"mesh_le.ply", "mesh_be.ply"}) {
        const std::string bytes = ReadFileBytes(kPlyData + "/" + name);
        const PlyFile ply = ParsePly(bytes, name);
        EXPECT_EQ(SerializePly(ply, ply.format), bytes) << name;
    }
}

// ---- Header parsing ---------------------------------------------------------------------------------------

TEST(PlyHeader, SizedTypeAliasesAndCrlf) {
    std::string text =
        "ply\r\nformat ascii 1.0\r\ncomment crlf file\r\nelement vertex 2\r\n"
        "property int8 a\r\nproperty uint8 b\r\nproperty int16 c\r\nproperty uint16 d\r\n"
        "property int32 e\r\nproperty uint32 f\r\nproperty float32 g\r\nproperty float64 h\r\n"
        "element face 1\r\nproperty list uint8 int32 vertex_indices\r\nend_header\r\n"
        "-1 2 -3 4 -5 6 0.5 -0.25\r\n1 2 3 4 5 6 7 8\r\n3 0 1 1\r\n";
    const PlyFile ply = ParsePly(text, "crlf.ply");
    EXPECT_EQ(ply.comments, std::vector<std::string>{"crlf file"});
    const PlyElement& v = ply.Element("vertex");
    const PlyType want[] = {PlyType::kInt8,  PlyType::kUInt8,  PlyType::kInt16,   PlyType::kUInt16,
                            PlyType::kInt32, PlyType::kUInt32, PlyType::kFloat32, PlyType::kFloat64};
    for (size_t i = 0; i < 8; ++i) EXPECT_EQ(v.properties()[i].type, want[i]);
    EXPECT_EQ(v.Column<int>("a"), (std::vector<int>{-1, 1}));
    EXPECT_EQ(v.Column<double>("h"), (std::vector<double>{-0.25, 8}));
    EXPECT_EQ(ply.Element("face").ListColumn("vertex_indices"),
              (std::vector<std::vector<int64_t>>{{0, 1, 1}}));
    // The writer uses the canonical spellings.
    const std::string out = SerializePly(ply, PlyFormat::kBinaryLittleEndian);
    EXPECT_NE(out.find("property char a\nproperty uchar b\nproperty short c\nproperty ushort d\n"
                       "property int e\nproperty uint f\nproperty float g\nproperty double h\n"
                       "element face 1\nproperty list uchar int vertex_indices\nend_header\n"),
              std::string::npos);
}

TEST(PlyHeader, BinaryBodyAfterCrlfEndHeader) {
    // A trailing blank after the magic word is tolerated too.
    std::string bytes =
        "ply \r\nformat binary_little_endian 1.0\r\nelement vertex 1\r\nproperty float x\r\nend_header\r\n";
    const float x = 1.25f;
    bytes.append(reinterpret_cast<const char*>(&x), 4);
    EXPECT_EQ(ParsePly(bytes, "m").Element("vertex").Column<float>("x"), std::vector<float>{1.25f});
}

TEST(PlyHeader, BadHeadersAreRejected) {
    const std::string le = "ply\nformat binary_little_endian 1.0\n";
    const std::string vx = "element 'vertex' property 'x'";
    const std::vector<std::tuple<std::string, std::string, std::string>> cases = {
        {"", "", "not a PLY file"},
        {"PLY\nformat ascii 1.0\nend_header\n", "", "not a PLY file"},
        {"ply", "", "not a PLY file"},
        {"plyx\nformat ascii 1.0\nend_header\n", "", "not a PLY file"},
        {"ply\nend_header\n", "header", "has no format line"},
        {"ply\nformat ascii 1.0\n", "header", "has no end_header"},
        {"ply\nformat utf8 1.0\nend_header\n", "header", "line 2: unknown format 'utf8'"},
        {"ply\nformat ascii 2.0\nend_header\n", "header", "line 2: unsupported version '2.0'"},
        {"ply\nformat ascii\nend_header\n", "header", "line 2: expected 'format <type> 1.0'"},
        {"ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n", "header", "line 3: second format line"},
        {le + "property float x\nend_header\n", "header", "line 3: property before any element"},
        {le + "element vertex 1\nproperty half x\nend_header\n", vx, "has unknown type 'half'"},
        {le + "element vertex 1\nproperty int64 x\nend_header\n", vx, "has unknown type 'int64'"},
        {le + "element vertex 1\nproperty float\nend_header\n", "header",
         "line 4: expected 'property <type> <name>'"},
        {le + "element vertex 1\nproperty float x y\nend_header\n", "header",
         "expected 'property <type> <name>'"},
        {le + "element vertex 1\nproperty float x\nproperty double x\nend_header\n", vx, "is declared twice"},
        {le + "element vertex 1\nelement vertex 1\nend_header\n", "element 'vertex'", "is declared twice"},
        {le + "element vertex -1\nend_header\n", "element 'vertex'", "has a bad count '-1'"},
        {le + "element vertex 1e3\nend_header\n", "element 'vertex'", "has a bad count '1e3'"},
        {le + "element vertex 99999999999999999999\nend_header\n", "element 'vertex'", "has a bad count"},
        {le + "element vertex\nend_header\n", "header", "line 3: expected 'element <name> <count>'"},
        {le + "element face 1\nproperty list float int v\nend_header\n", "element 'face' property 'v'",
         "has list length type 'float', expected an integer type"},
        {le + "element face 1\nproperty list uchar v\nend_header\n", "header",
         "expected 'property list <count type> <type> <name>'"},
        {le + "element face 1\nproperty list uchar foo v\nend_header\n", "element 'face' property 'v'",
         "has unknown type 'foo'"},
        {le + "end_header now\n", "header", "line 3: unexpected text after end_header"},
        {le + "vertex 3\nend_header\n", "header", "line 3: unknown keyword 'vertex'"},
    };
    for (const auto& [text, field, message] : cases) {
        SCOPED_TRACE(text);
        ExpectError(InputErrorOf([&] { ParsePly(text, "bad.ply"); }), "bad.ply", field, message);
    }
}

TEST(PlyHeader, OversizedHeaderIsCapped) {
    std::string text = "ply\nformat ascii 1.0\n";
    while (text.size() < (1u << 20) + 100)
        text += "comment padding padding padding padding padding padding\n";
    text += "end_header\n";
    ExpectError(InputErrorOf([&] { ParsePly(text, "big.ply"); }), "big.ply", "header", "is longer than 1 MB");
}

TEST(PlyHeader, CommentsKeepTheirText) {
    const PlyFile ply = ParsePly(
        "ply\nformat ascii 1.0\ncomment\ncomment  two  blanks \nobj_info a b\nend_header\n", "c.ply");
    EXPECT_EQ(ply.comments, (std::vector<std::string>{"", " two  blanks "}));
    EXPECT_EQ(ply.obj_info, std::vector<std::string>{"a b"});
    EXPECT_TRUE(ply.elements.empty());
}

// ---- Truncation and absurd sizes --------------------------------------------------------------------------

TEST(PlyTruncation, EveryCutOfABinaryFileFails) {
    for (const char* name : {"mesh_le.ply", "mesh_be.ply"}) {
        const std::string bytes = ReadFileBytes(kPlyData + "/" + name);
        for (size_t cut = 0; cut < bytes.size(); ++cut) {
            SCOPED_TRACE(std::string(name) + " cut at " + std::to_string(cut));
            InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, cut), name); });
        }
    }
}

TEST(PlyTruncation, MessageNamesElementAndRow) {
    const std::string bytes = ReadFileBytes(kPlyData + "/mesh_le.ply");
    const size_t body = bytes.find("end_header\n") + 11;
    const size_t vertex_row = 3 * 4 + 3 + 8 + 4 + 2 + 2 + 1 + 4;  // 36 bytes
    for (int row = 0; row < 5; ++row) {
        for (size_t extra : {size_t{0}, size_t{1}, vertex_row - 1}) {
            const size_t cut = body + row * vertex_row + extra;
            const Caught e = InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, cut), "m.ply"); });
            EXPECT_EQ(e.what, "m.ply: truncated: element 'vertex' row " + std::to_string(row) + " of 5");
        }
    }
    // Into the faces: row 0 is 1 + 3×4 + 2 bytes (indices, an empty weight list).
    const size_t faces = body + 5 * vertex_row;
    EXPECT_EQ(InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, faces + 15), "m.ply"); }).what,
              "m.ply: truncated: element 'face' row 1 of 5");
    EXPECT_EQ(InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, faces + 5), "m.ply"); }).what,
              "m.ply: truncated: element 'face' row 0 of 5 (list 'vertex_indices' of length 3)");
}

TEST(PlyTruncation, EveryCutOfAnAsciiFileBeforeItsLastValueFails) {
    const std::string bytes = ReadFileBytes(kPlyData + "/mesh_ascii.ply");
    // A cut inside the last value still leaves a well-formed (shorter) number, so stop before it.
    const size_t last_value = bytes.find_last_of(' ') + 1;
    for (size_t cut = 0; cut < last_value; ++cut) {
        SCOPED_TRACE("cut at " + std::to_string(cut));
        InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, cut), "a.ply"); });
    }
    const size_t body = bytes.find("end_header\n") + 11;
    EXPECT_EQ(InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, body), "a.ply"); }).what,
              "a.ply: truncated: element 'vertex' row 0 of 5");
    const size_t row2 = bytes.find('\n', bytes.find('\n', body) + 1) + 1;
    EXPECT_EQ(InputErrorOf([&] { ParsePly(std::string_view(bytes).substr(0, row2 + 4), "a.ply"); }).what,
              "a.ply: truncated: element 'vertex' row 2 of 5");
}

TEST(PlyTruncation, AbsurdCountsFailFastWithoutAllocating) {
    // Each would need terabytes if the count were trusted; a bad_alloc or a hang fails the test.
    const std::string scalars =
        "ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\n"
        "property double x\nproperty double y\nend_header\n0123456789abcdef";
    EXPECT_EQ(InputErrorOf([&] { ParsePly(scalars, "a.ply"); }).what,
              "a.ply: truncated: element 'vertex' row 1 of 99999999999");
    static const char kLists[] =
        "ply\nformat binary_big_endian 1.0\nelement face 9223372036854775807\n"
        "property list uint double v\nend_header\n\x00\x00\x00\x01........"
        "\xff\xff\xff\xff";
    const std::string lists(kLists, sizeof(kLists) - 1);  // holds NULs
    EXPECT_EQ(
        InputErrorOf([&] { ParsePly(lists, "a.ply"); }).what,
        "a.ply: truncated: element 'face' row 1 of 9223372036854775807 (list 'v' of length 4294967295)");
    const std::string ascii =
        "ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nend_header\n1\n2\n";
    EXPECT_EQ(InputErrorOf([&] { ParsePly(ascii, "a.ply"); }).what,
              "a.ply: truncated: element 'vertex' row 2 of 99999999999");
    const std::string ascii_list =
        "ply\nformat ascii 1.0\nelement f 3\nproperty list uint int v\nend_header\n"
        "4000000000 1 2\n";
    EXPECT_EQ(InputErrorOf([&] { ParsePly(ascii_list, "a.ply"); }).what,
              "a.ply: truncated: element 'f' row 0 of 3");
}

TEST(PlyTruncation, NegativeListLength) {
    std::string bytes =
        "ply\nformat binary_little_endian 1.0\nelement face 1\nproperty list char int v\nend_header\n";
    bytes += '\xff';
    ExpectError(InputErrorOf([&] { ParsePly(bytes, "n.ply"); }), "n.ply", "element 'face' property 'v'",
                "row 0: negative list length");
    const std::string ascii =
        "ply\nformat ascii 1.0\nelement face 1\nproperty list char int v\nend_header\n-1\n";
    ExpectError(InputErrorOf([&] { ParsePly(ascii, "n.ply"); }), "n.ply", "element 'face' property 'v'",
                "row 0: negative list length");
}

TEST(PlyTruncation, TrailingBytesAreIgnored) {
    const std::string bytes = ReadFileBytes(kPlyData + "/mesh_le.ply") + "trailing garbage";
    EXPECT_EQ(ParsePly(bytes, "t.ply").Element("face").count(), 5);
}

// ---- Ascii bodies -----------------------------------------------------------------------------------------

PlyFile ParseAscii(const std::string& props, const std::string& rows, int64_t count = 2) {
    return ParsePly("ply\nformat ascii 1.0\nelement vertex " + std::to_string(count) + "\n" + props +
                        "end_header\n" + rows,
                    "t.ply");
}

TEST(PlyAscii, RobustTokenising) {
    const PlyFile ply = ParseAscii("property float x\nproperty uchar c\nproperty double d\n",
                                   "\n  \t+1.5   +7\t-2e-3  \r\n\n\n  nan 0 inf\n\n");
    const PlyElement& v = ply.Element("vertex");
    EXPECT_EQ(v.Column<float>("x")[0], 1.5f);
    EXPECT_TRUE(std::isnan(v.Column<float>("x")[1]));
    EXPECT_EQ(v.Column<int>("c"), (std::vector<int>{7, 0}));
    EXPECT_EQ(v.Column<double>("d")[0], -2e-3);
    EXPECT_TRUE(std::isinf(v.Column<double>("d")[1]));
    // Underflow is kept as the nearest subnormal / zero; overflow of a finite literal is an error.
    const PlyFile tiny =
        ParseAscii("property float x\nproperty double d\n", "1e-45 1e-400\n1e-50 4.9e-324\n");
    EXPECT_EQ(tiny.Element("vertex").Column<float>("x")[0], std::numeric_limits<float>::denorm_min());
    EXPECT_EQ(tiny.Element("vertex").Column<double>("d")[1], std::numeric_limits<double>::denorm_min());
    // %.9g of FLT_MAX is above FLT_MAX as a decimal yet reads back as FLT_MAX.
    EXPECT_EQ(ParseAscii("property float x\n", "3.40282347e+38\n", 1).Element("vertex").Column<float>("x")[0],
              std::numeric_limits<float>::max());
}

TEST(PlyAscii, BadValuesNameThePropertyAndRow) {
    const std::string x = "element 'vertex' property 'x'";
    const std::string c = "element 'vertex' property 'c'";
    const std::string i = "element 'vertex' property 'i'";
    const std::vector<std::tuple<std::string, std::string, std::string, std::string>> cases = {
        {"property float x\n", "1\nabc\n", x, "row 1: 'abc' is not a valid float"},
        {"property float x\n", "1\n1e39\n", x, "row 1: '1e39' is not a valid float"},
        {"property double x\n", "1e999\n1\n", x, "row 0: '1e999' is not a valid double"},
        {"property uchar c\n", "255\n256\n", c, "row 1: '256' is not a valid uchar"},
        {"property char c\n", "-129\n0\n", c, "row 0: '-129' is not a valid char"},
        {"property int i\n", "1.5\n0\n", i, "row 0: '1.5' is not a valid int"},
        {"property uint i\n", "-1\n0\n", i, "row 0: '-1' is not a valid uint"},
        {"property uint i\n", "0x10\n0\n", i, "row 0: '0x10' is not a valid uint"},
        {"property float x\nproperty float y\n", "1 2 3\n4 5\n", "element 'vertex'",
         "row 0: 3 values on the line, expected 2"},
        {"property float x\nproperty float y\n", "1\n4 5\n", "element 'vertex'",
         "row 0: too few values on the line (1)"},
        {"property list uchar int v\n", "3 1 2\n0\n", "element 'vertex'",
         "row 0: too few values on the line (3)"},
    };
    for (const auto& [props, rows, field, message] : cases) {
        SCOPED_TRACE(rows);
        ExpectError(InputErrorOf([&] { ParseAscii(props, rows); }), "t.ply", field, message);
    }
}

// ---- Element API ------------------------------------------------------------------------------------------

TEST(PlyElementApi, ColumnsConvertOnlyRepresentableValues) {
    PlyFile ply;
    ply.source = "c.ply";
    PlyElement& v = ply.AddElement("vertex", 3);
    v.SetColumn<float>("f", PlyType::kFloat32, {1.0f, -2.0f, 3.5f});
    v.SetColumn<int>("i", PlyType::kInt32, {1, 300, -1});
    EXPECT_EQ(v.Column<double>("f"), (std::vector<double>{1.0, -2.0, 3.5}));
    EXPECT_EQ(v.Column<float>("i"), (std::vector<float>{1.0f, 300.0f, -1.0f}));
    EXPECT_EQ(v.Column<int16_t>("i"), (std::vector<int16_t>{1, 300, -1}));
    ExpectError(InputErrorOf([&] { v.Column<int>("f", ply.source); }), "c.ply",
                "element 'vertex' property 'f'", "row 2: value 3.5 does not fit in int32");
    ExpectError(InputErrorOf([&] { v.Column<uint8_t>("i", ply.source); }), "c.ply",
                "element 'vertex' property 'i'", "row 1: value 300 does not fit in uint8");
    ExpectError(InputErrorOf([&] { v.Column<uint32_t>("i"); }), "", "element 'vertex' property 'i'",
                "row 2: value -1 does not fit in uint32");
    ExpectError(InputErrorOf([&] { v.Column<float>("nope", "c.ply"); }), "c.ply",
                "element 'vertex' property 'nope'", "is missing");
    ExpectError(InputErrorOf([&] { ply.Element("face"); }), "c.ply", "element 'face'", "is missing");
    v.AddRaw(FloatList<float>("l", PlyType::kUInt8, {{1}, {}, {2.5f}}));
    ExpectError(InputErrorOf([&] { v.Column<float>("l"); }), "", "element 'vertex' property 'l'",
                "is a list");
    ExpectError(InputErrorOf([&] { v.ListColumn("f"); }), "", "element 'vertex' property 'f'", "is a scalar");
    ExpectError(InputErrorOf([&] { v.ListColumn("l"); }), "", "element 'vertex' property 'l'",
                "row 2: value 2.5 is not an integer");
    // Large integers through float-typed storage are exact where float can hold them.
    v.SetColumn<int64_t>("big", PlyType::kFloat64, {int64_t{1} << 53, -(int64_t{1} << 53), 0});
    EXPECT_EQ(v.Column<int64_t>("big")[0], int64_t{1} << 53);
}

TEST(PlyElementApi, SetReplaceRemoveAddRaw) {
    PlyElement v("vertex", 2);
    v.SetColumn<float>("a", PlyType::kFloat32, {1, 2});
    v.SetColumn<float>("b", PlyType::kFloat32, {3, 4});
    v.SetColumn<int>("a", PlyType::kUInt16, {5, 6});  // replaced in place: order stays a, b
    ASSERT_EQ(v.properties().size(), 2u);
    EXPECT_EQ(v.properties()[0].name, "a");
    EXPECT_EQ(v.properties()[0].type, PlyType::kUInt16);
    EXPECT_EQ(v.Column<int>("a"), (std::vector<int>{5, 6}));
    EXPECT_THROW(v.SetColumn<float>("c", PlyType::kFloat32, {1}), Error);     // wrong length
    EXPECT_THROW(v.SetColumn<int>("c", PlyType::kUInt8, {1, 256}), Error);    // does not fit
    EXPECT_THROW(v.SetColumn<float>("c", PlyType::kInt8, {1, 0.5f}), Error);  // not integral
    EXPECT_THROW(v.SetListColumn("l", PlyType::kFloat32, PlyType::kInt32, {{}, {}}), Error);
    EXPECT_THROW(v.SetListColumn("l", PlyType::kUInt8, PlyType::kInt32, {std::vector<int64_t>(256), {}}),
                 Error);
    PlyProperty copy = v.Property("b");
    // AddRaw does not search for duplicate names (readers stay linear); the writer refuses them.
    PlyFile twice;
    twice.AddElement("vertex", 2).AddRaw(copy);
    twice.Element("vertex").AddRaw(copy);
    EXPECT_THROW(SerializePly(twice, PlyFormat::kBinaryLittleEndian), Error);
    copy.name = "c";
    copy.data.pop_back();
    EXPECT_THROW(v.AddRaw(copy), Error);  // data does not match the count
    copy.data.push_back(0);
    v.AddRaw(copy);
    v.Remove("a");
    v.Remove("not there");
    ASSERT_EQ(v.properties().size(), 2u);
    EXPECT_EQ(v.properties()[0].name, "b");
    EXPECT_EQ(v.properties()[1].name, "c");
    EXPECT_FALSE(v.Has("a"));
}

TEST(PlyElementApi, PropertyOrderDoesNotChangeValues) {
    const std::string rows = "1 2 3\n4 5 6\n";
    const PlyFile a = ParseAscii("property float x\nproperty float y\nproperty float z\n", rows);
    const PlyFile b = ParseAscii("property float z\nproperty float x\nproperty float y\n", "3 1 2\n6 4 5\n");
    for (const char* name : {"x", "y", "z"}) {
        EXPECT_EQ(a.Element("vertex").Column<float>(name), b.Element("vertex").Column<float>(name)) << name;
    }
}

TEST(PlyWriter, RejectsWhatCannotBeWritten) {
    PlyFile ply;
    ply.comments = {"two\nlines"};
    EXPECT_THROW(SerializePly(ply, PlyFormat::kAscii), Error);
    PlyFile names;
    names.AddElement("has space", 1);
    EXPECT_THROW(SerializePly(names, PlyFormat::kAscii), Error);
    PlyFile dup;
    dup.AddElement("vertex", 1);
    EXPECT_THROW(dup.AddElement("vertex", 1), Error);
    dup.elements.emplace_back("vertex", 1);  // around AddElement's check
    EXPECT_THROW(SerializePly(dup, PlyFormat::kAscii), Error);
    // A 300-item list cannot carry a uchar count, in any format (SetListColumn refuses it too; build it raw).
    PlyFile lists;
    PlyProperty raw;
    raw.name = "vertex_indices";
    raw.is_list = true;
    raw.count_type = PlyType::kUInt8;
    raw.type = PlyType::kInt32;
    raw.data.assign(300 * 4, 0);
    raw.list_offsets = {0, 300};
    lists.AddElement("face", 1).AddRaw(raw);
    for (PlyFormat format :
         {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian, PlyFormat::kBinaryBigEndian}) {
        try {
            SerializePly(lists, format);
            ADD_FAILURE() << "300-item list written with a uchar count";
        } catch (const Error& e) {
            EXPECT_NE(std::string(e.what()).find("row 0: list length 300 does not fit in uchar"),
                      std::string::npos)
                << e.what();
        }
    }
}

}  // namespace
}  // namespace gh::io
