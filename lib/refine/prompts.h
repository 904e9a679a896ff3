// Per-view prompts: view-dependent suffixes (DESIGN §4: front |az| < 45°, back |az| > 135°, overhead
// elevation > 60°, else side) and FocalGaussian's focal prefixes for local cameras (seed 001: "Face ++ of
// <T>, side view", "Arm ++ of <T>, front view", "Two legs ++ of <T>, back view"; "++" asks the text encoder
// to up-weight the keyword).
#pragma once

#include <string>

#include "refine/cameras.h"

namespace gh::refine {

enum class ViewDirection { kFront, kSide, kBack, kOverhead };
const char* ViewDirectionName(ViewDirection direction);  // "front", "side", "back", "overhead"

// Azimuth in degrees (any range; wrapped to (−180, 180]) and elevation in degrees.
ViewDirection ClassifyView(double azimuth_deg, double elevation_deg);

struct PromptOptions {
    std::string subject;       // <T>: the text being refined ("a man in a red coat raising his arms")
    std::string negative;      // one negative prompt for every view (may be empty)
    bool view_suffix = true;   // append ", front view" etc.
    bool focal_prefix = true;  // local cameras: "Face ++ of …"
};

// The final prompt for one view: "<T>, side view", or for a local camera "Arm ++ of <T>, front view".
std::string ViewPrompt(const PromptOptions& options, const View& view);

}  // namespace gh::refine
