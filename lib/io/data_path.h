// Where the project's data files are found: the body model, the MiniLM weights, the parser lexicon, and
// whatever later modules ship under data/. One search order for all of them.
#pragma once

#include <string>

namespace gh::io {

// What to look for. `relative` is the path under a data folder ("body/anny_smpl.npz"); `probe`, when set,
// makes the entry a folder that must hold that file ("model.safetensors").
struct DataLookup {
    std::string what;      // for messages: "body model", "MiniLM weights"
    std::string env_var;   // a variable naming the file or folder itself: "GH_BODY_MODEL"
    std::string relative;  // under $GH_DATA_DIR or the build's data folder
    std::string probe;     // folder entries: the file inside that must exist; empty = the entry is a file
    std::string hint;      // appended to "not found": "pass --body MODEL.npz or set GH_BODY_MODEL"
};

// The data folder: $GH_DATA_DIR when set, else the source tree's data/ the build was configured with.
std::string DefaultDataDir();

// Resolves in order: `explicit_path` (when non-empty, it must exist: an error, never a fallback), $env_var
// (likewise), $GH_DATA_DIR/relative, the build's data/relative. Throws InputError naming the first place
// tried (with the probe file for folders): "FILE: <what> not found[ (from $VAR)][; <hint>]".
std::string ResolveDataPath(const std::string& explicit_path, const DataLookup& lookup);

}  // namespace gh::io
