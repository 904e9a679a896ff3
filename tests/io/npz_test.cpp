#include "io/npz.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/error.h"
#include "io/file.h"
#include "scratch.h"

namespace gh::io {
namespace {

const std::string kFixtures = std::string(GH_TEST_DATA) + "/npz/";

void Put(std::string& out, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

uint64_t Get(const std::string& s, size_t pos, int n) {
    uint64_t v = 0;
    for (int i = 0; i < n; ++i) v |= uint64_t{static_cast<uint8_t>(s[pos + i])} << (8 * i);
    return v;
}

void Patch(std::string& s, size_t pos, uint64_t v, int n) {
    for (int i = 0; i < n; ++i) s[pos + i] = static_cast<char>((v >> (8 * i)) & 0xFF);
}

// A raw .npy with the header text exactly as given (no padding), for header-parsing cases.
std::string Npy(const std::string& dict, std::string_view data, int major = 1) {
    std::string out("\x93NUMPY", 6);
    out.push_back(static_cast<char>(major));
    out.push_back(0);
    Put(out, dict.size(), major == 1 ? 2 : 4);
    return out + dict + std::string(data);
}

// Bitwise CRC-32 (IEEE), independent of the library's zlib call.
uint32_t Crc(std::string_view s) {
    uint32_t c = 0xFFFFFFFF;
    for (unsigned char b : s) {
        c ^= b;
        for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1)));
    }
    return ~c;
}

// Appends little-endian fields given as {value, byte count}.
void Fields(std::string& out, std::initializer_list<std::pair<uint64_t, int>> fields) {
    for (const auto& [v, n] : fields) Put(out, v, n);
}

// A stored ZIP built here, independently of the library's writer. With `zip64` every size and offset goes
// through ZIP64 extra fields and end records, as writers do for archives over 4 GiB.
std::string MakeZip(const std::vector<std::pair<std::string, std::string>>& members, bool zip64) {
    const uint64_t m32 = 0xFFFFFFFF, m16 = 0xFFFF;
    std::string out, cd;
    for (const auto& [name, data] : members) {
        const uint64_t offset = out.size(), size = data.size(), crc = Crc(data);
        const uint64_t size32 = zip64 ? m32 : size;
        // signature, version, flags, method, time+date, crc, sizes, name and extra lengths
        Fields(out, {{0x04034b50, 4}, {45, 2}, {0, 2}, {0, 2}, {0, 4}, {crc, 4}, {size32, 4}, {size32, 4}});
        Fields(out, {{name.size(), 2}, {zip64 ? 20 : 0, 2}});
        out += name;
        if (zip64) Fields(out, {{1, 2}, {16, 2}, {size, 8}, {size, 8}});
        out += data;
        // + version made by, ..., comment length, disk, attributes, local header offset
        Fields(cd, {{0x02014b50, 4}, {45, 2}, {45, 2}, {0, 2}, {0, 2}, {0, 4}, {crc, 4}, {size32, 4}});
        Fields(cd, {{size32, 4}, {name.size(), 2}, {zip64 ? 28 : 0, 2}, {0, 2}, {0, 2}, {0, 2}, {0, 4}});
        Fields(cd, {{zip64 ? m32 : offset, 4}});
        cd += name;
        if (zip64) Fields(cd, {{1, 2}, {24, 2}, {size, 8}, {size, 8}, {offset, 8}});
    }
    const uint64_t cd_offset = out.size(), n = members.size();
    out += cd;
    if (zip64) {
        const uint64_t end64 = out.size();
        Fields(out, {{0x06064b50, 4}, {44, 8}, {45, 2}, {45, 2}, {0, 4}, {0, 4}});
        Fields(out, {{n, 8}, {n, 8}, {cd.size(), 8}, {cd_offset, 8}});
        Fields(out, {{0x07064b50, 4}, {0, 4}, {end64, 8}, {1, 4}});  // the locator
    }
    Fields(out, {{0x06054b50, 4}, {0, 2}, {0, 2}, {zip64 ? m16 : n, 2}, {zip64 ? m16 : n, 2}});
    Fields(out, {{zip64 ? m32 : cd.size(), 4}, {zip64 ? m32 : cd_offset, 4}, {0, 2}});
    return out;
}

// The what() of the InputError `f` throws; fails the test when it throws nothing or something else.
template <class F>
std::string InputErrorOf(F f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    } catch (const std::exception& e) {
        ADD_FAILURE() << "expected InputError, got: " << e.what();
        return "";
    }
    ADD_FAILURE() << "expected InputError, nothing thrown";
    return "";
}

Array Half(std::vector<int64_t> shape, const std::vector<float>& values) {
    Array a;
    a.dtype = DType::kF2;
    a.shape = std::move(shape);
    for (float v : values) {
        const uint16_t h = FloatToHalf(v);
        a.data.push_back(static_cast<uint8_t>(h & 0xFF));
        a.data.push_back(static_cast<uint8_t>(h >> 8));
    }
    return a;
}

// One array of every dtype, with edge values, 0-d and empty shapes.
Npz EveryDType() {
    Npz npz;
    npz.Set("b", Array::From<bool>({3}, {true, false, true}));
    npz.Set("i1", Array::From<int8_t>({3}, {-128, 0, 127}));
    npz.Set("i2", Array::From<int16_t>({2, 2}, {-32768, 1, 2, 32767}));
    npz.Set("i4", Array::From<int32_t>({1, 3}, {std::numeric_limits<int32_t>::min(), 0, 7}));
    npz.Set("i8", Array::From<int64_t>(
                      {2}, {std::numeric_limits<int64_t>::min(), std::numeric_limits<int64_t>::max()}));
    npz.Set("u1", Array::From<uint8_t>({2}, {0, 255}));
    npz.Set("u2", Array::From<uint16_t>({2}, {0, 65535}));
    npz.Set("u4", Array::From<uint32_t>({2}, {0, 4294967295u}));
    npz.Set("u8", Array::From<uint64_t>({2}, {0, std::numeric_limits<uint64_t>::max()}));
    npz.Set("f2", Half({3}, {1.0f, -0.5f, 65504.0f}));
    npz.Set("f4", Array::From<float>({2, 1, 2}, {1.5f, -0.0f, 3.0e38f, 1e-45f}));
    npz.Set("f8", Array::From<double>({3}, {3.141592653589793, -1e300, 5e-324}));
    npz.Set("scalar", Array::From<double>({}, {2.5}));
    npz.Set("empty", Array::From<float>({0}, {}));
    npz.Set("empty_2d", Array::From<int32_t>({2, 0, 3}, {}));
    npz.Set("text", Array::FromStrings({2}, {"plain", "héllo 日本 🙂"}));
    npz.Set("word", Array::FromString("naïve"));
    npz.Set("no_strings", Array::FromStrings({0}, {}));
    return npz;
}

void ExpectSameArrays(const Npz& want, const Npz& got) {
    ASSERT_EQ(want.keys(), got.keys());
    for (const std::string& key : want.keys()) {
        const Array& a = want.Get(key);
        const Array& b = got.Get(key);
        EXPECT_EQ(a.dtype, b.dtype) << key;
        EXPECT_EQ(a.shape, b.shape) << key;
        EXPECT_EQ(a.str_len, b.str_len) << key;
        EXPECT_EQ(a.data, b.data) << key;
    }
}

TEST(NpzNames, DescrNameAndShape) {
    EXPECT_EQ(DTypeDescr(DType::kF4), "<f4");
    EXPECT_EQ(DTypeDescr(DType::kBool), "|b1");
    EXPECT_EQ(DTypeDescr(DType::kU1), "|u1");
    EXPECT_EQ(DTypeDescr(DType::kUnicode, 12), "<U12");
    EXPECT_EQ(DTypeName(DType::kI8), "int64");
    EXPECT_EQ(DTypeName(DType::kUnicode), "str");
    EXPECT_EQ(ShapeString({3, 69}), "(3,69)");
    EXPECT_EQ(ShapeString({5}), "(5,)");
    EXPECT_EQ(ShapeString({}), "()");
}

TEST(NpzHalf, KnownValues) {
    EXPECT_EQ(FloatToHalf(1.0f), 0x3C00);
    EXPECT_EQ(FloatToHalf(-2.0f), 0xC000);
    EXPECT_EQ(FloatToHalf(65504.0f), 0x7BFF);
    EXPECT_EQ(FloatToHalf(65519.0f), 0x7BFF);                          // rounds down
    EXPECT_EQ(FloatToHalf(65520.0f), 0x7C00);                          // rounds to inf
    EXPECT_EQ(FloatToHalf(std::ldexp(1.0f, -24)), 0x0001);             // least subnormal
    EXPECT_EQ(FloatToHalf(std::ldexp(1.0f, -25)), 0x0000);             // a tie: rounds to even (zero)
    EXPECT_EQ(FloatToHalf(std::ldexp(3.0f, -25)), 0x0002);             // a tie: rounds to even
    EXPECT_EQ(FloatToHalf(std::ldexp(1.0f, -14)), 0x0400);             // least normal
    EXPECT_EQ(FloatToHalf(1.0f + std::ldexp(1.0f, -11)), 0x3C00);      // tie to even
    EXPECT_EQ(FloatToHalf(1.0f + 3 * std::ldexp(1.0f, -11)), 0x3C02);  // tie to even
    EXPECT_EQ(FloatToHalf(-0.0f), 0x8000);
    EXPECT_EQ(FloatToHalf(std::numeric_limits<float>::infinity()), 0x7C00);
    EXPECT_EQ(FloatToHalf(-std::numeric_limits<float>::infinity()), 0xFC00);
    EXPECT_EQ(FloatToHalf(std::numeric_limits<float>::quiet_NaN()) & 0x7C00, 0x7C00);
    EXPECT_NE(FloatToHalf(std::numeric_limits<float>::quiet_NaN()) & 0x3FF, 0);
    EXPECT_EQ(HalfToFloat(0x3555), 0.333251953125f);
    EXPECT_EQ(HalfToFloat(0x03FF), std::ldexp(1023.0f, -24));  // largest subnormal
    EXPECT_TRUE(std::isnan(HalfToFloat(0x7E00)));
    EXPECT_TRUE(std::signbit(HalfToFloat(0x8000)));
}

TEST(NpzHalf, EveryHalfSurvivesFloatAndBack) {
    for (uint32_t h = 0; h <= 0xFFFF; ++h) {
        const float f = HalfToFloat(static_cast<uint16_t>(h));
        if (std::isnan(f)) {
            EXPECT_EQ(FloatToHalf(f) & 0x7C00, 0x7C00) << h;
            EXPECT_NE(FloatToHalf(f) & 0x3FF, 0) << h;
        } else {
            EXPECT_EQ(FloatToHalf(f), h) << h;
        }
    }
}

TEST(NpzRoundTrip, EveryDTypeStoredAndDeflated) {
    const Npz npz = EveryDType();
    for (bool compress : {false, true}) {
        const std::string bytes = SerializeNpz(npz, compress);
        const Npz back = ParseNpz(bytes, "mem.npz");
        ExpectSameArrays(npz, back);
        EXPECT_EQ(back.source(), "mem.npz");
        EXPECT_EQ(back.Get("i8").As<int64_t>()[0], std::numeric_limits<int64_t>::min());
        EXPECT_EQ(back.Get("u8").As<uint64_t>()[1], std::numeric_limits<uint64_t>::max());
        EXPECT_EQ(back.Get("f2").As<float>(), (std::vector<float>{1.0f, -0.5f, 65504.0f}));
        EXPECT_EQ(back.Get("f8").As<double>()[2], 5e-324);
        EXPECT_TRUE(std::signbit(back.Get("f4").As<float>()[1]));
        EXPECT_EQ(back.Get("scalar").size(), 1);
        EXPECT_EQ(back.Get("scalar").As<double>(), std::vector<double>{2.5});
        EXPECT_EQ(back.Get("empty_2d").size(), 0);
        EXPECT_EQ(back.Get("text").Strings(), (std::vector<std::string>{"plain", "héllo 日本 🙂"}));
        EXPECT_EQ(back.GetString("word"), "naïve");
        EXPECT_TRUE(back.Get("no_strings").Strings().empty());
    }
    EXPECT_LT(SerializeNpz(npz, true).size(), SerializeNpz(npz, false).size());
}

TEST(NpzRoundTrip, OutputIsDeterministic) {
    EXPECT_EQ(SerializeNpz(EveryDType(), true), SerializeNpz(EveryDType(), true));
}

TEST(NpzRoundTrip, EmptyArchive) {
    const std::string bytes = SerializeNpz(Npz(), true);
    EXPECT_EQ(bytes.size(), 22u);  // just the end record, as np.savez writes
    EXPECT_TRUE(ParseNpz(bytes, "e.npz").keys().empty());
}

TEST(NpzRoundTrip, WriteAndReadFile) {
    const std::filesystem::path dir = gh::test::ScratchDir("io_npz");
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "a.npz").string();
    WriteNpz(path, EveryDType());
    const Npz back = ReadNpz(path);
    EXPECT_EQ(back.source(), path);
    ExpectSameArrays(EveryDType(), back);
    std::filesystem::remove_all(dir);
    EXPECT_NE(InputErrorOf([&] { ReadNpz(path); }).find(path), std::string::npos);
}

TEST(NpyWriter, HeaderIsPaddedTo64Bytes) {
    for (const Array& a : {Array::From<float>({3, 4}, std::vector<float>(12)), Array::FromString("x"),
                           Array::From<int64_t>({1, 2, 3, 4, 5, 6}, std::vector<int64_t>(720))}) {
        const std::string npy = SerializeNpy(a);
        ASSERT_EQ(npy.substr(0, 8), std::string("\x93NUMPY\x01\x00", 8));
        const size_t data_begin = 10 + Get(npy, 8, 2);
        EXPECT_EQ(data_begin % 64, 0u);
        EXPECT_EQ(npy[data_begin - 1], '\n');
        EXPECT_EQ(npy.size() - data_begin, a.data.size());
    }
}

TEST(NpyWriter, LongHeaderUsesVersion2) {
    // numpy caps ndim at 64, but the format allows any: 22000 unit axes make a header over 64 KiB.
    const Array a = Array::From<float>(std::vector<int64_t>(22000, 1), {4.5f});
    const std::string npy = SerializeNpy(a);
    ASSERT_EQ(npy[6], 2);
    EXPECT_EQ((12 + Get(npy, 8, 4)) % 64, 0u);
    const Array back = ParseNpy(npy, "m", "k");
    EXPECT_EQ(back.shape, a.shape);
    EXPECT_EQ(back.As<float>(), std::vector<float>{4.5f});
}

TEST(NpyWriter, RejectsInconsistentArray) {
    Array a = Array::From<float>({2}, {1, 2});
    a.data.pop_back();
    EXPECT_THROW(SerializeNpy(a), Error);
    a.shape = {-2};
    EXPECT_THROW(SerializeNpy(a), Error);
}

TEST(NpyReader, HeaderSpellings) {
    const std::string four(reinterpret_cast<const char*>(std::vector<float>{1, 2, 3, 4}.data()), 16);
    struct Case {
        std::string dict;
        std::vector<int64_t> shape;
    };
    const std::vector<Case> cases = {
        {"{'descr': '<f4', 'fortran_order': False, 'shape': (4,), }", {4}},
        {"{'shape': (2, 2), 'fortran_order': False, 'descr': '<f4'}", {2, 2}},
        {"{\"descr\":\"<f4\",\"fortran_order\":False,\"shape\":(4,)}   \n", {4}},
        {"  {  'descr' : '<f4' ,\t'fortran_order' : False , 'shape' : ( 1 , 4 , ) , }", {1, 4}},
        {"{'descr': '<f4', 'fortran_order': False, 'shape': (2L, 2L), }", {2, 2}},
        {"{'descr': '<f4', 'fortran_order': False, 'shape': (), }", {}},
        {"{'descr': '=f4', 'fortran_order': False, 'shape': (4,), }", {4}},
        {"{'descr': 'f4', 'fortran_order': False, 'shape': (4,), }", {4}},
    };
    for (const Case& c : cases) {
        const Array a = ParseNpy(Npy(c.dict, four), "m.npy", "k");
        EXPECT_EQ(a.shape, c.shape) << c.dict;
        EXPECT_EQ(a.As<float>()[0], 1.0f) << c.dict;
    }
}

TEST(NpyReader, BadHeaders) {
    const std::string data(16, '\0');
    for (const char* dict : {
             "{'descr': '<f4', 'fortran_order': False}",
             "{'descr': '<f4', 'shape': (4,)}",
             "{'fortran_order': False, 'shape': (4,)}",
             "{'descr': '<f4', 'fortran_order': Maybe, 'shape': (4,)}",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (-4,)}",
             "{'descr': '<f4', 'fortran_order': False, 'shape': [4]}",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (4,), 'extra': 1}",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (4,)} junk",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (4,)",
             "{'descr: '<f4', 'fortran_order': False, 'shape': (4,)}",
             "{'descr': '<f4', 'fortran_order': False, 'shape': (99999999999999999999,)}",
             "",
         }) {
        const std::string msg = InputErrorOf([&] { ParseNpy(Npy(dict, data), "m.npy", "k"); });
        EXPECT_NE(msg.find("m.npy: key 'k' has a bad .npy header"), std::string::npos)
            << dict << " -> " << msg;
    }
}

TEST(NpyReader, UnsupportedDTypesNameTheKey) {
    const std::string data(64, '\0');
    const std::vector<std::pair<std::string, std::string>> cases = {
        {"'|O'", "object array"},
        {"[('x', '<f4'), ('y', '<i4')]", "structured dtype"},
        {"'<M8[ns]'", "datetime dtype '<M8[ns]'"},
        {"'<m8[s]'", "datetime dtype"},
        {"'<c8'", "unsupported dtype '<c8'"},
        {"'|S3'", "unsupported dtype '|S3'"},
        {"'|V4'", "unsupported dtype"},
        {"'<f16'", "unsupported dtype"},
        {"'<i3'", "unsupported dtype"},
        {"'<b2'", "unsupported dtype"},
        {"'<U'", "unsupported dtype"},
        {"''", "unsupported dtype"},
    };
    for (const auto& [descr, want] : cases) {
        const std::string dict = "{'descr': " + descr + ", 'fortran_order': False, 'shape': (2,), }";
        const std::string msg = InputErrorOf([&] { ParseNpy(Npy(dict, data), "x.npz", "poses"); });
        EXPECT_EQ(msg.rfind("x.npz: key 'poses' ", 0), 0u) << msg;
        EXPECT_NE(msg.find(want), std::string::npos) << descr << " -> " << msg;
    }
}

TEST(NpyReader, BigEndianIsSwapped) {
    const std::string i4("\x00\x00\x00\x01\xFF\xFF\xFF\xFE", 8);
    EXPECT_EQ(
        ParseNpy(Npy("{'descr': '>i4', 'fortran_order': False, 'shape': (2,)}", i4), "m", "k").As<int32_t>(),
        (std::vector<int32_t>{1, -2}));
    const std::string f8("\x3F\xF0\0\0\0\0\0\0\xC0\x04\0\0\0\0\0\0", 16);  // 1.0, -2.5
    EXPECT_EQ(
        ParseNpy(Npy("{'descr': '>f8', 'fortran_order': False, 'shape': (2,)}", f8), "m", "k").As<double>(),
        (std::vector<double>{1.0, -2.5}));
    const std::string f2("\x3C\x00\xB8\x00", 4);  // 1.0, -0.5
    EXPECT_EQ(
        ParseNpy(Npy("{'descr': '>f2', 'fortran_order': False, 'shape': (2,)}", f2), "m", "k").As<float>(),
        (std::vector<float>{1.0f, -0.5f}));
    const std::string u2("\x00\x00\x00\xFC\x00\x00\x20\xAC", 8);  // "ü€"
    EXPECT_EQ(ParseNpy(Npy("{'descr': '>U2', 'fortran_order': False, 'shape': ()}", u2), "m", "k").Strings(),
              std::vector<std::string>{"ü€"});
    const std::string b1("\x00\x02", 2);  // any nonzero byte is True; held as 1
    EXPECT_EQ(ParseNpy(Npy("{'descr': '|b1', 'fortran_order': False, 'shape': (2,)}", b1), "m", "k").data,
              (std::vector<uint8_t>{0, 1}));
}

TEST(NpyReader, FortranOrderBecomesCOrder) {
    for (const std::vector<int64_t>& shape :
         std::vector<std::vector<int64_t>>{{2, 3}, {2, 3, 4}, {3, 1, 2, 2}, {4}}) {
        // Element value = its C-order flat index; write the data column-major (first axis fastest).
        const size_t n = shape.size();
        int64_t count = 1;
        for (int64_t d : shape) count *= d;
        std::vector<int32_t> fortran;
        std::vector<int64_t> idx(n, 0);
        for (int64_t f = 0; f < count; ++f) {
            int64_t c = 0;
            for (size_t k = 0; k < n; ++k) c = c * shape[k] + idx[k];
            fortran.push_back(static_cast<int32_t>(c));
            for (size_t k = 0; k < n && ++idx[k] == shape[k]; ++k) idx[k] = 0;
        }
        std::string dims;
        for (int64_t d : shape) dims += std::to_string(d) + ",";
        const std::string dict = "{'descr': '<i4', 'fortran_order': True, 'shape': (" + dims + ")}";
        const Array a = ParseNpy(
            Npy(dict, {reinterpret_cast<const char*>(fortran.data()), 4 * fortran.size()}), "m", "k");
        std::vector<int32_t> want(count);
        for (int64_t i = 0; i < count; ++i) want[i] = static_cast<int32_t>(i);
        EXPECT_EQ(a.As<int32_t>(), want) << ShapeString(shape);
    }
}

TEST(NpyReader, Versions2And3) {
    const std::string data("\x01\x00\x00\x00\x02\x00\x00\x00", 8);
    for (int major : {2, 3}) {
        const Array a =
            ParseNpy(Npy("{'descr': '<i4', 'fortran_order': False, 'shape': (2,)}", data, major), "m", "k");
        EXPECT_EQ(a.As<int32_t>(), (std::vector<int32_t>{1, 2}));
    }
    EXPECT_NE(
        InputErrorOf([&] { ParseNpy(Npy("{}", data, 4), "m", "k"); }).find("unsupported .npy version 4.0"),
        std::string::npos);
}

TEST(NpyReader, LyingShapesAreRejectedWithoutAllocating) {
    const std::string four(16, '\0');
    const std::string huge = "{'descr': '<f4', 'fortran_order': False, 'shape': (1000000000, 1000000000)}";
    EXPECT_NE(InputErrorOf([&] { ParseNpy(Npy(huge, four), "m", "k"); }).find("is truncated"),
              std::string::npos);
    const std::string overflow =
        "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296)}";
    EXPECT_NE(InputErrorOf([&] { ParseNpy(Npy(overflow, four), "m", "k"); }).find("too large"),
              std::string::npos);
    const std::string wide = "{'descr': '<U1099511627775', 'fortran_order': False, 'shape': (4,)}";
    EXPECT_NE(InputErrorOf([&] { ParseNpy(Npy(wide, four), "m", "k"); }).find("is truncated"),
              std::string::npos);
    const std::string zero = "{'descr': '<U0', 'fortran_order': False, 'shape': (1000000000000,)}";
    EXPECT_NE(InputErrorOf([&] { ParseNpy(Npy(zero, ""), "m", "k"); }).find("zero-length"),
              std::string::npos);
    EXPECT_NE(InputErrorOf([&] {
                  ParseNpy(std::string("\x93NUMPY\x01\x00\xFF\x00{", 11), "m", "k");
              }).find("truncated .npy header"),
              std::string::npos);
}

TEST(NpzFixtures, MatchTheValuesNumpyWrote) {
    std::ifstream in(kFixtures + "expected.json");
    ASSERT_TRUE(in) << kFixtures;
    const auto expected = nlohmann::ordered_json::parse(in);
    ASSERT_EQ(expected["arrays"].size(), 8u);
    for (const auto& [file, arrays] : expected["arrays"].items()) {
        SCOPED_TRACE(file);
        const Npz npz = ReadNpz(kFixtures + file);
        std::vector<std::string> keys;
        for (const auto& [key, info] : arrays.items()) keys.push_back(key);
        ASSERT_EQ(npz.keys(), keys);
        for (const auto& [key, info] : arrays.items()) {
            SCOPED_TRACE(key);
            const Array& a = npz.Get(key);
            const std::string descr = info["descr"];
            EXPECT_EQ(DTypeDescr(a.dtype, a.str_len), descr);
            EXPECT_EQ(a.shape, info["shape"].get<std::vector<int64_t>>());
            const auto& values = info["values"];
            ASSERT_EQ(static_cast<size_t>(a.size()), values.size());
            if (descr[1] == 'U') {
                EXPECT_EQ(a.Strings(), values.get<std::vector<std::string>>());
            } else if (descr[1] == 'b') {
                EXPECT_EQ(a.As<bool>(), values.get<std::vector<bool>>());
            } else if (descr[1] == 'u') {
                EXPECT_EQ(a.As<uint64_t>(), values.get<std::vector<uint64_t>>());
            } else if (descr[1] == 'i') {
                EXPECT_EQ(a.As<int64_t>(), values.get<std::vector<int64_t>>());
            } else {
                const std::vector<double> got = a.As<double>();
                for (size_t i = 0; i < got.size(); ++i) {
                    const auto& v = values[i];
                    const double want = !v.is_string() ? v.get<double>()
                                        : v == "nan"   ? std::nan("")
                                        : v == "inf"   ? HUGE_VAL
                                                       : -HUGE_VAL;
                    if (std::isnan(want)) {
                        EXPECT_TRUE(std::isnan(got[i])) << i;
                    } else {
                        EXPECT_EQ(got[i], want) << i;
                        EXPECT_EQ(std::signbit(got[i]), std::signbit(want)) << i;
                    }
                }
            }
        }
    }
}

TEST(NpzFixtures, RejectedFilesNameFileAndKey) {
    std::ifstream in(kFixtures + "expected.json");
    const auto expected = nlohmann::ordered_json::parse(in);
    ASSERT_GE(expected["rejected"].size(), 4u);
    for (const auto& [file, info] : expected["rejected"].items()) {
        const std::string path = kFixtures + file;
        try {
            ReadNpz(path);
            ADD_FAILURE() << file << " was accepted";
        } catch (const InputError& e) {
            EXPECT_EQ(e.file(), path);
            EXPECT_EQ(e.field(), "key '" + info["key"].get<std::string>() + "'");
            EXPECT_NE(e.message().find(info["message"].get<std::string>()), std::string::npos) << e.what();
        }
    }
}

// SMPL-X archives mix arrays with pickled dicts: kSkip keeps the arrays and fails only on use of the rest.
TEST(NpzFixtures, SkipPolicyKeepsTheSupportedMembers) {
    std::ifstream in(kFixtures + "expected.json");
    const auto expected = nlohmann::ordered_json::parse(in);
    for (const auto& [file, info] : expected["rejected"].items()) {
        const std::string path = kFixtures + file;
        const std::string key = info["key"].get<std::string>();
        Npz npz = ReadNpz(path, NpzUnsupported::kSkip);
        EXPECT_EQ(npz.GetInts("ok"), (std::vector<int64_t>{0, 1})) << file;
        EXPECT_FALSE(npz.Has(key));
        EXPECT_EQ(npz.skipped().count(key), 1u);
        try {
            npz.Get(key);
            ADD_FAILURE() << file;
        } catch (const InputError& e) {
            EXPECT_EQ(e.field(), "key '" + key + "'");
            EXPECT_NE(e.message().find(info["message"].get<std::string>()), std::string::npos) << e.what();
        }
    }
    // Damage is never skipped.
    std::string bytes = ReadFileBytes(kFixtures + "object.npz");
    EXPECT_THROW(
        ParseNpz(std::string_view(bytes).substr(0, bytes.size() / 2), "cut.npz", NpzUnsupported::kSkip),
        InputError);
}

TEST(NpzBad, TruncatedAtEveryCut) {
    std::ifstream in(kFixtures + "dtypes_deflated.npz", std::ios::binary);
    const std::string fixture((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    ASSERT_FALSE(fixture.empty());
    Npz small;
    small.Set("a", Array::From<float>({4}, {1, 2, 3, 4}));
    small.Set("s", Array::FromString("text"));
    for (const std::string& bytes : {SerializeNpz(small, false), SerializeNpz(small, true), fixture}) {
        for (size_t cut = 0; cut < bytes.size(); ++cut) {
            EXPECT_THROW(ParseNpz(std::string_view(bytes).substr(0, cut), "cut.npz"), InputError) << cut;
        }
    }
}

// ReadNpz maps files instead of reading them: the same typed, one-line errors for files cut on disk, an empty
// file and a folder as for bytes in memory.
TEST(NpzBad, TruncatedFilesOnDiskNameThePath) {
    const std::filesystem::path dir = gh::test::ScratchDir("io_npz");
    std::filesystem::create_directories(dir);
    const std::string path = (dir / "cut.npz").string();
    Npz small;
    small.Set("a", Array::From<float>({4}, {1, 2, 3, 4}));
    for (bool compress : {false, true}) {
        const std::string bytes = SerializeNpz(small, compress);
        for (size_t cut = 0; cut < bytes.size(); cut += 7) {
            std::ofstream(path, std::ios::binary) << bytes.substr(0, cut);
            const std::string msg = InputErrorOf([&] { ReadNpz(path); });
            EXPECT_NE(msg.find(path), std::string::npos) << cut;
            EXPECT_EQ(msg.find('\n'), std::string::npos) << cut;
        }
        std::ofstream(path, std::ios::binary) << bytes;
        EXPECT_EQ(ReadNpz(path).Get("a").As<float>(), (std::vector<float>{1, 2, 3, 4}));
    }
    EXPECT_NE(InputErrorOf([&] { ReadNpz(dir.string()); }).find("is a directory"), std::string::npos);
    std::filesystem::remove_all(dir);
}

TEST(NpzBad, DamagedBytesThrowInputErrorOrParse) {
    for (bool compress : {false, true}) {
        std::string bytes = SerializeNpz(EveryDType(), compress);
        for (size_t pos = 0; pos < bytes.size(); ++pos) {
            for (uint8_t flip : {0x01, 0x80, 0xFF}) {
                bytes[pos] = static_cast<char>(bytes[pos] ^ flip);
                try {
                    const Npz npz = ParseNpz(bytes, "bad.npz");
                    ParseNpz(SerializeNpz(npz, false), "again.npz");  // stored: keeps the loop fast
                } catch (const InputError&) {
                } catch (const std::exception& e) {
                    ADD_FAILURE() << "byte " << pos << " ^ " << int{flip} << ": " << e.what();
                }
                bytes[pos] = static_cast<char>(bytes[pos] ^ flip);
            }
        }
    }
}

TEST(NpzBad, CrcMismatchNamesTheKey) {
    Npz npz;
    npz.Set("poses", Array::From<float>({2}, {1, 2}));
    std::string bytes = SerializeNpz(npz, false);
    const size_t data_begin = 30 + std::string("poses.npy").size() + 128;  // local header, name, npy header
    ASSERT_EQ(Get(bytes, data_begin, 4), 0x3F800000u);                     // 1.0f
    bytes[data_begin] ^= 1;
    EXPECT_EQ(InputErrorOf([&] { ParseNpz(bytes, "p.npz"); }),
              "p.npz: key 'poses' fails its CRC check (archive damaged)");
}

// Skipped members are not inflated or checked: a damaged member a reader does not need does not fail it.
TEST(NpzSkip, SkippedMembersAreAbsentAndUnchecked) {
    Npz npz;
    npz.Set("poses", Array::From<float>({2}, {1, 2}));
    npz.Set("betas", Array::From<float>({1}, {3}));
    std::string bytes = SerializeNpz(npz, false);
    const size_t data_begin = 30 + std::string("poses.npy").size() + 128;
    bytes[data_begin] ^= 1;  // poses fails its CRC now
    const Npz got = ParseNpz(bytes, "p.npz", NpzUnsupported::kReject, {"poses"});
    EXPECT_FALSE(got.Has("poses"));
    ASSERT_TRUE(got.Has("betas"));
    EXPECT_EQ(got.GetFloats("betas"), std::vector<float>{3});
    EXPECT_THROW(ParseNpz(bytes, "p.npz"), InputError);
}

TEST(NpzBad, NotAnArchive) {
    EXPECT_NE(InputErrorOf([] { ParseNpz("", "-"); }).find("empty input"), std::string::npos);
    EXPECT_NE(InputErrorOf([] { ParseNpz("hello", "h.npz"); }).find("not an .npz archive"),
              std::string::npos);
    EXPECT_NE(InputErrorOf([] { ParseNpz(std::string(100, 'x'), "h.npz"); }).find("end-of-central-directory"),
              std::string::npos);
    const std::string npy = SerializeNpy(Array::From<float>({40}, std::vector<float>(40)));
    EXPECT_NE(InputErrorOf([&] { ParseNpz(npy, "a.npy"); }).find("single .npy array"), std::string::npos);
}

TEST(NpzBad, LyingZipFieldsAreRejected) {
    Npz npz;
    npz.Set("a", Array::From<float>({64}, std::vector<float>(64, 1.0f)));
    const std::string good = SerializeNpz(npz, true);
    const size_t end = good.size() - 22, cd = Get(good, end + 16, 4);
    ASSERT_EQ(Get(good, cd, 4), 0x02014b50u);
    auto patched = [&](size_t pos, uint64_t v, int n) {
        std::string s = good;
        Patch(s, pos, v, n);
        return s;
    };
    // A 4 GiB uncompressed size on a tiny member: fails on the data, allocating only what inflate produced.
    EXPECT_NE(
        InputErrorOf([&] { ParseNpz(patched(cd + 24, 0xFFFFFFF0, 4), "z.npz"); }).find("corrupt deflate"),
        std::string::npos);
    EXPECT_NE(InputErrorOf([&] { ParseNpz(patched(cd + 24, 10, 4), "z.npz"); }).find("corrupt deflate"),
              std::string::npos);
    EXPECT_NE(InputErrorOf([&] { ParseNpz(patched(cd + 20, 0xFFFFFF00, 4), "z.npz"); }).find("truncated"),
              std::string::npos);
    EXPECT_NE(InputErrorOf([&] { ParseNpz(patched(cd + 42, 0x7FFFFFFF, 4), "z.npz"); }).find("local header"),
              std::string::npos);
    EXPECT_NE(
        InputErrorOf([&] { ParseNpz(patched(end + 10, 0xFFFF, 2), "z.npz"); }).find("central directory"),
        std::string::npos);
    EXPECT_NE(
        InputErrorOf([&] { ParseNpz(patched(end + 16, 0xFFFFFFF0, 4), "z.npz"); }).find("central directory"),
        std::string::npos);
    EXPECT_NE(InputErrorOf([&] { ParseNpz(patched(cd + 10, 12, 2), "z.npz"); }).find("compression method 12"),
              std::string::npos);
    EXPECT_NE(InputErrorOf([&] { ParseNpz(patched(cd + 8, 1, 2), "z.npz"); }).find("encrypted"),
              std::string::npos);
}

TEST(NpzBad, OverlappingMembersAreRejected) {
    Npz npz;
    npz.Set("a", Array::From<float>({4}, {1, 2, 3, 4}));
    npz.Set("b", Array::From<float>({4}, {1, 2, 3, 4}));
    std::string bytes = SerializeNpz(npz, false);
    const size_t cd = Get(bytes, bytes.size() - 22 + 16, 4);
    Patch(bytes, cd + 20, Get(bytes, cd + 20, 4) + 40,
          4);  // the first member's data now runs into the second
    EXPECT_NE(InputErrorOf([&] { ParseNpz(bytes, "o.npz"); }).find("overlapping members"), std::string::npos);
}

TEST(NpzBad, MembersMustBeNpyAndUnique) {
    const std::string npy = SerializeNpy(Array::From<int32_t>({}, {1}));
    EXPECT_EQ(InputErrorOf([&] {
                  ParseNpz(MakeZip({{"readme.txt", "hi"}}, false), "r.npz");
              }),
              "r.npz: member 'readme.txt' is not an .npy array (an .npz holds only .npy files)");
    EXPECT_NE(InputErrorOf([&] {
                  ParseNpz(MakeZip({{"a.npy", npy}, {"a.npy", npy}}, false), "r.npz");
              }).find("key 'a' appears twice"),
              std::string::npos);
    EXPECT_NE(InputErrorOf([&] {
                  ParseNpz(MakeZip({{"a.npy", "not npy"}}, false), "r.npz");
              }).find("key 'a' is not a .npy array"),
              std::string::npos);
    EXPECT_EQ(ParseNpz(MakeZip({{"dir/", ""}, {"dir/a.npy", npy}}, false), "r.npz").keys(),
              std::vector<std::string>{"dir/a"});
}

TEST(NpzZip64, ReadsZip64ExtraFieldsAndEndRecords) {
    const Npz npz = EveryDType();
    std::vector<std::pair<std::string, std::string>> members;
    for (const std::string& key : npz.keys()) members.emplace_back(key + ".npy", SerializeNpy(npz.Get(key)));
    for (bool zip64 : {false, true}) ExpectSameArrays(npz, ParseNpz(MakeZip(members, zip64), "z64.npz"));
}

TEST(NpzZip64, MoreThan65535MembersRoundTrip) {
    Npz npz;
    for (int32_t i = 0; i < 70000; ++i) npz.Set("k" + std::to_string(i), Array::From<int32_t>({}, {i}));
    const std::string bytes = SerializeNpz(npz, false);
    EXPECT_NE(bytes.find(std::string("PK\x06\x06", 4)), std::string::npos);  // the ZIP64 end record
    EXPECT_EQ(Get(bytes, bytes.size() - 22 + 10, 2), 0xFFFFu);
    const Npz back = ParseNpz(bytes, "many.npz");
    ASSERT_EQ(back.keys().size(), 70000u);
    EXPECT_EQ(back.keys()[69999], "k69999");
    EXPECT_EQ(back.GetInts("k65536"), std::vector<int64_t>{65536});
}

TEST(NpzArray, FromChecksCounts) {
    EXPECT_THROW(Array::From<float>({2, 2}, {1, 2, 3}), Error);
    EXPECT_THROW(Array::From<float>({-1}, {}), Error);
    EXPECT_THROW(Array::FromStrings({2}, {"a"}), Error);
    EXPECT_THROW(Array::FromStrings({1}, {"\xC3"}), Error);          // cut multi-byte sequence
    EXPECT_THROW(Array::FromStrings({1}, {"\xC0\x80"}), Error);      // overlong
    EXPECT_THROW(Array::FromStrings({1}, {"\xED\xA0\x80"}), Error);  // surrogate
}

TEST(NpzArray, StringsAreUcs4WithTheLongestLength) {
    const Array a = Array::FromStrings({2, 2}, {"a", "héllo", "日本語", "🙂"});
    EXPECT_EQ(a.dtype, DType::kUnicode);
    EXPECT_EQ(a.str_len, 5);
    EXPECT_EQ(a.itemsize(), 20);
    EXPECT_EQ(Get(std::string(a.data.begin(), a.data.end()), 60, 4), 0x1F642u);  // 🙂 as one code point
    EXPECT_EQ(a.Strings(), (std::vector<std::string>{"a", "héllo", "日本語", "🙂"}));
    EXPECT_EQ(Array::FromStrings({2}, {"", ""}).str_len, 1);
    EXPECT_EQ(Array::FromStrings({2}, {"", ""}).Strings(), (std::vector<std::string>{"", ""}));
    EXPECT_THROW(a.As<float>(), Error);
    EXPECT_THROW(Array::From<float>({1}, {1}).Strings(), Error);
}

TEST(NpzArray, AsConverts) {
    EXPECT_EQ(Array::From<bool>({2}, {true, false}).As<int32_t>(), (std::vector<int32_t>{1, 0}));
    EXPECT_EQ(Array::From<int16_t>({2}, {-3, 4}).As<double>(), (std::vector<double>{-3, 4}));
    EXPECT_EQ(Array::From<float>({2}, {0.0f, -2.0f}).As<bool>(), (std::vector<bool>{false, true}));
    EXPECT_EQ(Array::From<double>({2}, {-1.9, 2.9}).As<int64_t>(), (std::vector<int64_t>{-1, 2}));
    // Float → integer outside the range is undefined in C++, so it throws.
    EXPECT_THROW(Array::From<float>({1}, {NAN}).As<int32_t>(), Error);
    EXPECT_THROW(Array::From<double>({1}, {300.0}).As<uint8_t>(), Error);
    EXPECT_THROW(Array::From<double>({1}, {-1.0}).As<uint32_t>(), Error);
    EXPECT_THROW(Array::From<double>({1}, {9.3e18}).As<int64_t>(), Error);
    EXPECT_EQ(Array::From<double>({1}, {255.5}).As<uint8_t>(), std::vector<uint8_t>{255});
}

TEST(NpzAccess, GetMissingListsTheKeys) {
    Npz npz("pose.npz");
    EXPECT_EQ(InputErrorOf([&] { npz.Get("poses"); }), "pose.npz: key 'poses' is missing (no keys)");
    npz.Set("betas", Array::From<float>({1}, {0}));
    npz.Set("trans", Array::From<float>({1}, {0}));
    try {
        npz.Get("poses");
        ADD_FAILURE();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "pose.npz");
        EXPECT_EQ(e.field(), "key 'poses'");
        EXPECT_EQ(e.message(), "is missing (keys: betas, trans)");
    }
}

TEST(NpzAccess, SetReplacesInPlaceAndEraseRemoves) {
    Npz npz;
    npz.Set("a", Array::From<int32_t>({}, {1}));
    npz.Set("b", Array::From<int32_t>({}, {2}));
    npz.Set("c", Array::From<int32_t>({}, {3}));
    npz.Set("a", Array::From<int32_t>({}, {10}));
    EXPECT_EQ(npz.keys(), (std::vector<std::string>{"a", "b", "c"}));
    EXPECT_EQ(npz.GetInts("a"), std::vector<int64_t>{10});
    npz.Erase("b");
    npz.Erase("nope");
    EXPECT_EQ(npz.keys(), (std::vector<std::string>{"a", "c"}));
    EXPECT_FALSE(npz.Has("b"));
    EXPECT_EQ(ParseNpz(SerializeNpz(npz), "m").keys(), (std::vector<std::string>{"a", "c"}));
}

TEST(NpzAccess, GetFloatsRejectsNonFinite) {
    Npz npz("pose.npz");
    npz.Set("poses", Array::From<float>({2, 3}, {0, 1, 2, 3, NAN, 5}));
    npz.Set("h", Half({2}, {1.0f, INFINITY}));
    npz.Set("big", Array::From<double>({2}, {1.0, 1e300}));
    npz.Set("ints", Array::From<int16_t>({2}, {-1, 7}));
    npz.Set("s", Array::FromString("x"));
    EXPECT_EQ(InputErrorOf([&] { npz.GetFloats("poses"); }),
              "pose.npz: key 'poses' has a non-finite value nan at flat index 4");
    EXPECT_EQ(InputErrorOf([&] { npz.GetDoubles("poses"); }),
              "pose.npz: key 'poses' has a non-finite value nan at flat index 4");
    EXPECT_EQ(InputErrorOf([&] { npz.GetFloats("h"); }),
              "pose.npz: key 'h' has a non-finite value inf at flat index 1");
    EXPECT_NE(InputErrorOf([&] { npz.GetFloats("big"); }).find("1e+300 (overflows float32) at flat index 1"),
              std::string::npos);
    EXPECT_EQ(npz.GetDoubles("big"), (std::vector<double>{1.0, 1e300}));
    EXPECT_EQ(npz.GetFloats("ints"), (std::vector<float>{-1, 7}));
    EXPECT_EQ(InputErrorOf([&] { npz.GetFloats("s"); }),
              "pose.npz: key 's' is str, expected a numeric array");
}

TEST(NpzAccess, GetIntsTakesIntegersAndBoolsOnly) {
    Npz npz("m.npz");
    npz.Set("f", Array::From<float>({1}, {1}));
    npz.Set("b", Array::From<bool>({2}, {true, false}));
    npz.Set("u", Array::From<uint64_t>({2}, {1, std::numeric_limits<uint64_t>::max()}));
    npz.Set("u4", Array::From<uint32_t>({1}, {4294967295u}));
    EXPECT_EQ(InputErrorOf([&] { npz.GetInts("f"); }),
              "m.npz: key 'f' is float32, expected an integer array");
    EXPECT_EQ(npz.GetInts("b"), (std::vector<int64_t>{1, 0}));
    EXPECT_EQ(npz.GetInts("u4"), (std::vector<int64_t>{4294967295}));
    EXPECT_NE(InputErrorOf([&] { npz.GetInts("u"); }).find("at flat index 1, too large for int64"),
              std::string::npos);
}

TEST(NpzAccess, GetStringWantsOneStr) {
    Npz npz("p.npz");
    npz.Set("scalar", Array::FromString("a person walks"));
    npz.Set("one", Array::FromStrings({1}, {"ünï"}));
    npz.Set("two", Array::FromStrings({2}, {"a", "b"}));
    npz.Set("num", Array::From<float>({}, {1}));
    EXPECT_EQ(npz.GetString("scalar"), "a person walks");
    EXPECT_EQ(npz.GetString("one"), "ünï");
    EXPECT_EQ(InputErrorOf([&] { npz.GetString("two"); }),
              "p.npz: key 'two' is str (2,), expected a string (a 0-d or 1-element str array)");
    EXPECT_NE(InputErrorOf([&] { npz.GetString("num"); }).find("is float32 ()"), std::string::npos);
}

TEST(NpzAccess, RequireShapeMessage) {
    Npz npz("pose.npz");
    npz.Set("poses", Array::From<float>({3, 69}, std::vector<float>(3 * 69)));
    EXPECT_NO_THROW(npz.RequireShape("poses", {-1, 69}, "(N,69)"));
    EXPECT_NO_THROW(npz.RequireShape("poses", {3, 69}, "(3,69)"));
    EXPECT_EQ(InputErrorOf([&] {
                  npz.RequireShape("poses", {-1, 72}, "(N,72)");
              }),
              "pose.npz: key 'poses' has shape (3,69), expected (N,72)");
    EXPECT_EQ(InputErrorOf([&] { npz.RequireShape("poses", {-1}, "(N,)"); }),
              "pose.npz: key 'poses' has shape (3,69), expected (N,)");
    EXPECT_NE(InputErrorOf([&] { npz.RequireShape("betas", {10}, "(10,)"); }).find("is missing"),
              std::string::npos);
}

}  // namespace
}  // namespace gh::io
