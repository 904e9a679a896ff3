#include "refine/prompts.h"

#include <cmath>

namespace gh::refine {

const char* ViewDirectionName(ViewDirection direction) {
    switch (direction) {
        case ViewDirection::kFront:
            return "front";
        case ViewDirection::kSide:
            return "side";
        case ViewDirection::kBack:
            return "back";
        case ViewDirection::kOverhead:
            return "overhead";
    }
    return "?";
}

ViewDirection ClassifyView(double azimuth_deg, double elevation_deg) {
    if (elevation_deg > 60) return ViewDirection::kOverhead;
    double az = std::fmod(azimuth_deg, 360.0);
    if (az > 180) az -= 360;
    if (az <= -180) az += 360;
    const double a = std::abs(az);
    if (a < 45) return ViewDirection::kFront;
    if (a > 135) return ViewDirection::kBack;
    return ViewDirection::kSide;
}

std::string ViewPrompt(const PromptOptions& options, const View& view) {
    const std::string direction = ViewDirectionName(ClassifyView(view.azimuth_deg, view.elevation_deg));
    std::string text = options.subject;
    if (options.focal_prefix) {
        switch (view.focus) {
            case Focus::kHead:
                text = "Face ++ of " + text;
                break;
            case Focus::kArms:
                text = "Arm ++ of " + text;
                break;
            case Focus::kLegs:
                text = "Two legs ++ of " + text;
                break;
            case Focus::kBody:
                break;
        }
    }
    if (options.view_suffix) text += ", " + direction + " view";
    return text;
}

}  // namespace gh::refine
