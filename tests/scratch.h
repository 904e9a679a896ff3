// A scratch folder of the test's own. `make test` runs every discovered test as its own process, two at a
// time, so a fixed temp path that two tests share races: one test's fixture removes or rewrites the other's
// (the HumanMl3d fixture did, in CI). The folder's name carries the test's name and the process id.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <string>

namespace gh::test {

// <temp>/gh_<tag>_<Suite>.<Test>_<pid>, created; outside a test, <temp>/gh_<tag>_<pid>.
inline std::filesystem::path ScratchDir(const std::string& tag) {
    std::string name = "gh_" + tag;
    if (const auto* info = ::testing::UnitTest::GetInstance()->current_test_info()) {
        std::string test = std::string(info->test_suite_name()) + "." + info->name();
        std::replace(test.begin(), test.end(), '/', '_');  // parameterised names: Suite/Test/0
        name += "_" + test;
    }
    name += "_" + std::to_string(::getpid());
    const std::filesystem::path dir = std::filesystem::temp_directory_path() / name;
    std::filesystem::create_directories(dir);
    return dir;
}

}  // namespace gh::test
