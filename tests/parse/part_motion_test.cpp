// The part-motion head (parse/part_motion.h): the C++ forward pass against the logits the training script's
// torch model gave for the same prompts (tests/parse/part_motion_golden.json, written with the shipped
// weights by scripts/train_part_motion.py) and the loader's errors. The head inside the meaning parser:
// meaning_parser_test (the free-form sets) and the partparse CLI tests.
#include "parse/part_motion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "io/error.h"
#include "io/file.h"
#include "scratch.h"
#include "text/minilm.h"

namespace gh::parse {
namespace {

using nlohmann::json;

const text::MiniLmEncoder& Encoder() {
    static const text::MiniLmEncoder enc = text::MiniLmEncoder::Load("");
    return enc;
}

TEST(PartMotionHead, MatchesTheTrainingScriptsLogits) {
    const PartMotionHead head = PartMotionHead::Load(ResolvePartMotionPath(""));
    const json golden =
        json::parse(io::ReadFileBytes(std::string(GH_PARSE_TEST_DIR) + "/part_motion_golden.json"));
    ASSERT_GE(golden.size(), 8u);
    double worst = 0;
    for (const auto& row : golden) {
        std::array<float, kNumParts> bits{};
        for (int p = 0; p < kNumParts; ++p) bits[p] = row.at("parser")[p].get<float>();
        const auto got = head.Logits(Encoder().EncodeTokens(row.at("prompt").get<std::string>()), bits);
        for (int p = 0; p < kNumParts; ++p) {
            const double want = row.at("logits")[p].get<double>();
            worst = std::max(worst, std::abs(got[p] - want));
            EXPECT_NEAR(got[p], want, 2e-3 * (1 + std::abs(want))) << row.at("prompt") << " part " << p;
        }
    }
    std::cout << "worst |C++ - torch| logit: " << worst << "\n";
}

// A copy of the shipped file with one tensor's header entry or data changed.
std::string Damaged(const std::string& from, const std::string& to) {
    std::string bytes = io::ReadFileBytes(ResolvePartMotionPath(""));
    const auto pos = bytes.find(from);
    if (pos != std::string::npos) bytes.replace(pos, from.size(), to);
    return bytes;
}

std::string WriteTemp(const std::string& name, const std::string& bytes) {
    const std::string path = (gh::test::ScratchDir("parse_part_motion") / name).string();
    std::ofstream(path, std::ios::binary) << bytes;
    return path;
}

TEST(PartMotionHead, LoadErrorsNameTheFileAndTensor) {
    const std::string full = io::ReadFileBytes(ResolvePartMotionPath(""));
    const std::string truncated = WriteTemp("head_truncated.safetensors", full.substr(0, full.size() / 2));
    try {
        PartMotionHead::Load(truncated);
        FAIL() << "a truncated file loaded";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("head_truncated.safetensors"), std::string::npos) << e.what();
    }
    // "att" renamed: a missing tensor.
    const std::string renamed = WriteTemp("head_renamed.safetensors", Damaged("\"att\"", "\"atx\""));
    try {
        PartMotionHead::Load(renamed);
        FAIL() << "a file without 'att' loaded";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("att"), std::string::npos) << e.what();
    }
    // A NaN in c (the last tensor: its 6 floats end the file).
    std::string nan_bytes = full;
    const float nan = std::nanf("");
    std::memcpy(&nan_bytes[nan_bytes.size() - 4], &nan, 4);
    const std::string with_nan = WriteTemp("head_nan.safetensors", nan_bytes);
    try {
        PartMotionHead::Load(with_nan);
        FAIL() << "a NaN weight loaded";
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
    }
    EXPECT_THROW(PartMotionHead::Load(::testing::TempDir() + "no_such_head.safetensors"), InputError);
    EXPECT_THROW(ResolvePartMotionPath(::testing::TempDir() + "no_such_head.safetensors"), InputError);
    std::filesystem::remove_all(gh::test::ScratchDir("parse_part_motion"));
}

TEST(PartMotionHead, RejectsTokenStatesOfTheWrongWidth) {
    const PartMotionHead head = PartMotionHead::Load(ResolvePartMotionPath(""));
    EXPECT_THROW(head.Logits(PartMotionHead::Tokens::Zero(3, 100), {}), Error);
    EXPECT_THROW(head.Logits(PartMotionHead::Tokens::Zero(0, 384), {}), Error);
}

}  // namespace
}  // namespace gh::parse
