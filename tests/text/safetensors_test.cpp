#include "text/safetensors.h"

#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "io/error.h"

namespace gh::text {
namespace {

// A safetensors file built in code: 8-byte little-endian length, the JSON header, then `data`.
std::string MakeFile(const std::string& header, const std::string& data) {
    std::string out(8, '\0');
    uint64_t n = header.size();
    for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xFF);
    return out + header + data;
}

std::string FloatBytes(const std::vector<float>& v) {
    std::string s(v.size() * 4, '\0');
    std::memcpy(s.data(), v.data(), s.size());
    return s;
}

std::string ErrorOf(const std::string& bytes) {
    try {
        SafeTensors::Parse(bytes, "m.safetensors");
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "m.safetensors");
        return e.what();
    }
    ADD_FAILURE() << "no error";
    return "";
}

TEST(SafeTensors, ReadsFloatDtypes) {
    // F32 [2,2], F16 [3] (1, -2, 0.5), BF16 [2] (1, -3), I64 [1].
    std::string data = FloatBytes({1, 2, 3, 4});
    const uint16_t f16[] = {0x3C00, 0xC000, 0x3800};
    const uint16_t bf16[] = {0x3F80, 0xC040};
    data.append(reinterpret_cast<const char*>(f16), 6);
    data.append(reinterpret_cast<const char*>(bf16), 4);
    const int64_t i64 = 7;
    data.append(reinterpret_cast<const char*>(&i64), 8);
    const std::string header = R"({"__metadata__": {"format": "pt"},)"
                               R"( "w": {"dtype": "F32", "shape": [2, 2], "data_offsets": [0, 16]},)"
                               R"( "h": {"dtype": "F16", "shape": [3], "data_offsets": [16, 22]},)"
                               R"( "b": {"dtype": "BF16", "shape": [2], "data_offsets": [22, 26]},)"
                               R"( "i": {"dtype": "I64", "shape": [1], "data_offsets": [26, 34]}})";
    const SafeTensors st = SafeTensors::Parse(MakeFile(header, data), "m.safetensors");
    EXPECT_EQ(st.tensors().size(), 4u);
    EXPECT_EQ(st.metadata().at("format"), "pt");
    EXPECT_EQ(st.Floats("w", {2, 2}), (std::vector<float>{1, 2, 3, 4}));
    EXPECT_EQ(st.Floats("w", {-1, 2}), (std::vector<float>{1, 2, 3, 4}));
    EXPECT_EQ(st.Floats("h"), (std::vector<float>{1, -2, 0.5}));
    EXPECT_EQ(st.Floats("b"), (std::vector<float>{1, -3}));
    EXPECT_EQ(st.Info("i").dtype, "I64");
    try {
        st.Floats("w", {4});
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), "m.safetensors: tensor 'w' has shape (2,2), expected (4,)");
    }
    try {
        st.Floats("missing");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), "m.safetensors: tensor 'missing' is missing");
    }
    EXPECT_THROW(st.Floats("i"), InputError);  // not a float dtype
}

TEST(SafeTensors, RejectsDamagedFiles) {
    const std::string data = FloatBytes({1, 2, 3, 4});
    const std::string ok = R"({"w": {"dtype": "F32", "shape": [4], "data_offsets": [0, 16]}})";
    EXPECT_NO_THROW(SafeTensors::Parse(MakeFile(ok, data), "m"));

    EXPECT_NE(ErrorOf("abc").find("shorter than"), std::string::npos);
    std::string huge = MakeFile(ok, data);
    huge[6] = 1;  // header length ≈ 2^48
    EXPECT_NE(ErrorOf(huge).find("exceeds the file size"), std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile("{not json", data)).find("not valid JSON"), std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile("[1, 2]", data)).find("not a JSON object"), std::string::npos);
    // Truncated data: the tensor's end lies past the file's end.
    EXPECT_NE(ErrorOf(MakeFile(ok, data.substr(0, 12))).find("tensor 'w' data_offsets [0, 16] lie outside"),
              std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile(R"({"w": {"dtype": "F32", "shape": [3], "data_offsets": [0, 16]}})", data))
                  .find("tensor 'w' holds 16 bytes, but F32 (3,) needs 12"),
              std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile(R"({"w": {"dtype": "Q4", "shape": [4], "data_offsets": [0, 16]}})", data))
                  .find("unknown dtype 'Q4'"),
              std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile(R"({"w": {"dtype": "F32", "shape": [-4], "data_offsets": [0, 16]}})", data))
                  .find("non-negative"),
              std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile(R"({"w": {"dtype": "F32", "shape": [4], "data_offsets": [16, 0]}})", data))
                  .find("lie outside"),
              std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile(R"({"w": {"dtype": "F32", "shape": [4]}})", data)).find("data_offsets"),
              std::string::npos);
    EXPECT_NE(
        ErrorOf(
            MakeFile(R"({"w": {"dtype": "F32", "shape": [4611686018427387904, 4], "data_offsets": [0, 16]}})",
                     data))
            .find("too large"),
        std::string::npos);
    EXPECT_NE(ErrorOf(MakeFile(R"({"a": {"dtype": "F32", "shape": [3], "data_offsets": [0, 12]},)"
                               R"( "b": {"dtype": "F32", "shape": [2], "data_offsets": [8, 16]}})",
                               data))
                  .find("tensor 'b' overlaps tensor 'a'"),
              std::string::npos);
}

TEST(SafeTensors, MissingFileNamesThePath) {
    try {
        SafeTensors::Read("/nonexistent/model.safetensors");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "/nonexistent/model.safetensors");
    }
}

}  // namespace
}  // namespace gh::text
