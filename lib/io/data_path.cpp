#include "io/data_path.h"

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "io/error.h"

#ifndef GH_DEFAULT_DATA_DIR
#define GH_DEFAULT_DATA_DIR "data"
#endif

namespace gh::io {
namespace {

std::string Probed(const std::string& path, const DataLookup& lookup) {
    return lookup.probe.empty() ? path : path + "/" + lookup.probe;
}

bool Usable(const std::string& path, const DataLookup& lookup) {
    std::error_code ec;
    if (lookup.probe.empty()) return std::filesystem::exists(path, ec);
    return std::filesystem::is_directory(path, ec) && std::filesystem::exists(Probed(path, lookup), ec);
}

[[noreturn]] void NotFound(const std::string& path, const DataLookup& lookup, const std::string& from) {
    std::string message = lookup.what + " not found";
    if (!from.empty()) message += " (from $" + from + ")";
    if (!lookup.hint.empty()) message += "; " + lookup.hint;
    throw InputError(Probed(path, lookup), "", message);
}

std::string Env(const std::string& name) {
    const char* value = name.empty() ? nullptr : std::getenv(name.c_str());
    return value ? value : "";
}

}  // namespace

std::string DefaultDataDir() {
    const std::string env = Env("GH_DATA_DIR");
    return env.empty() ? GH_DEFAULT_DATA_DIR : env;
}

std::string ResolveDataPath(const std::string& explicit_path, const DataLookup& lookup) {
    if (!explicit_path.empty()) {
        if (!Usable(explicit_path, lookup)) NotFound(explicit_path, lookup, "");
        return explicit_path;
    }
    if (const std::string env = Env(lookup.env_var); !env.empty()) {
        if (!Usable(env, lookup)) NotFound(env, lookup, lookup.env_var);
        return env;
    }
    std::vector<std::string> tried;
    if (const std::string data = Env("GH_DATA_DIR"); !data.empty())
        tried.push_back(data + "/" + lookup.relative);
    tried.push_back(std::string(GH_DEFAULT_DATA_DIR) + "/" + lookup.relative);
    for (const auto& path : tried) {
        if (Usable(path, lookup)) return path;
    }
    NotFound(tried.front(), lookup, "");
}

}  // namespace gh::io
