#include "refine/palette_guidance.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "body/body_model.h"
#include "io/data_path.h"
#include "io/error.h"
#include "io/file.h"
#include "io/gaussian_ply.h"

namespace gh::refine {
namespace {

using nlohmann::json;

int PartIndex(const std::string& name, const std::string& source, const std::string& field) {
    for (int p = 0; p < body::kNumParts; ++p) {
        if (name == body::kPartNames[p]) return p;
    }
    throw InputError(source, field, "names an unknown part '" + name + "'");
}

std::string Lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    for (char& c : s) {
        if (c == ',' || c == '.' || c == ';' || c == '!' || c == '?' || c == '(' || c == ')') c = ' ';
    }
    return " " + s + " ";
}

// Every position where " phrase " occurs in the padded, lower-cased text.
std::vector<size_t> FindWord(const std::string& text, const std::string& phrase) {
    std::vector<size_t> at;
    const std::string needle = " " + phrase + " ";
    for (size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) at.push_back(p);
    return at;
}

}  // namespace

Palette PaletteFromText(const std::string& text, const std::string& table_path) {
    const std::string path = io::ResolveDataPath(table_path, {.what = "palette table",
                                                              .env_var = "GH_PALETTE",
                                                              .relative = "refine/palette.json",
                                                              .probe = "",
                                                              .hint = "set $GH_PALETTE or $GH_DATA_DIR"});
    json table;
    try {
        table = json::parse(io::ReadFileBytes(path));
    } catch (const json::exception& e) {
        throw InputError(path, "", std::string("is not valid JSON: ") + e.what());
    }
    std::map<std::string, Eigen::Vector3f> colors;
    std::vector<std::pair<std::string, std::vector<int>>> garments;
    try {
        for (const auto& [name, rgb] : table.at("colors").items()) {
            if (!rgb.is_array() || rgb.size() != 3)
                throw InputError(path, "colors." + name, "must be [r, g, b]");
            Eigen::Vector3f c(rgb[0].get<float>(), rgb[1].get<float>(), rgb[2].get<float>());
            if (!(c.minCoeff() >= 0 && c.maxCoeff() <= 1))
                throw InputError(path, "colors." + name, "must lie in [0, 1]");
            colors[name] = c;
        }
        for (const auto& [name, parts] : table.at("garments").items()) {
            std::vector<int> ids;
            for (const auto& p : parts)
                ids.push_back(PartIndex(p.get<std::string>(), path, "garments." + name));
            garments.emplace_back(name, ids);
        }
    } catch (const json::exception& e) {
        throw InputError(path, "", std::string("malformed table: ") + e.what());
    }
    auto color = [&](const std::string& name, const std::string& field) {
        auto it = colors.find(name);
        if (it == colors.end()) throw InputError(path, field, "names an unknown colour '" + name + "'");
        return it->second;
    };
    Palette out;
    try {
        for (int p = 0; p < body::kNumParts; ++p) {
            out.part_colors[p] = color(table.at("defaults").at(body::kPartNames[p]).get<std::string>(),
                                       std::string("defaults.") + body::kPartNames[p]);
        }
        const std::string t = Lower(text);
        for (const auto& [role, parts] : table.at("roles").items()) {
            if (FindWord(t, role).empty()) continue;
            for (const auto& [part, name] : parts.items()) {
                out.part_colors[PartIndex(part, path, "roles." + role)] =
                    color(name.get<std::string>(), "roles." + role);
            }
            out.matched.push_back(role);
        }
        // Longest colour names first, so "dark blue" wins over "blue".
        std::vector<std::string> names;
        for (const auto& [name, c] : colors) names.push_back(name);
        std::stable_sort(names.begin(), names.end(),
                         [](const auto& a, const auto& b) { return a.size() > b.size(); });
        std::vector<int> outfit;
        for (const auto& p : table.at("outfit_parts"))
            outfit.push_back(PartIndex(p.get<std::string>(), path, "outfit_parts"));
        for (const auto& name : names) {
            for (const std::string lead : {"in ", "dressed in ", "wearing "}) {
                for (size_t at : FindWord(t, lead + name)) {
                    // "in red" but not "in red jeans" (that is a garment, below).
                    const size_t after = at + lead.size() + name.size() + 2;
                    bool garment_follows = false;
                    for (const auto& [g, ids] : garments)
                        garment_follows |= t.compare(after, g.size() + 1, g + " ") == 0;
                    if (garment_follows) continue;
                    for (int p : outfit) out.part_colors[p] = colors[name];
                    out.matched.push_back("in " + name);
                }
            }
        }
        std::vector<std::pair<std::string, std::vector<int>>> by_length = garments;
        std::stable_sort(by_length.begin(), by_length.end(),
                         [](const auto& a, const auto& b) { return a.first.size() < b.first.size(); });
        for (const auto& [g, ids] : by_length) {  // longer garments last: "tank top" overrides "top"
            for (const auto& name : names) {
                if (FindWord(t, name + " " + g).empty()) continue;
                for (int p : ids) out.part_colors[p] = colors[name];
                out.matched.push_back(name + " " + g);
                break;  // the longest colour name that matches
            }
        }
    } catch (const json::exception& e) {
        throw InputError(path, "", std::string("malformed table: ") + e.what());
    }
    return out;
}

PaletteGuidance::PaletteGuidance(Palette palette, std::vector<uint8_t> part_labels)
    : palette_(std::move(palette)), part_labels_(std::move(part_labels)) {
    for (uint8_t p : part_labels_) {
        if (p >= body::kNumParts)
            throw Error("palette guidance: part label " + std::to_string(p) + " out of range");
    }
}

void PaletteGuidance::RenderTarget(const splat::GaussianView& g, const splat::Camera& camera,
                                   const splat::RenderOptions& options, splat::RenderOutput* out) {
    if (static_cast<int64_t>(part_labels_.size()) != g.count) {
        throw Error("palette guidance: " + std::to_string(part_labels_.size()) + " part labels for " +
                    std::to_string(g.count) + " Gaussians");
    }
    const int K = (g.sh_degree + 1) * (g.sh_degree + 1);
    target_sh_.assign(static_cast<size_t>(g.count * K * 3), 0.0f);
    for (int64_t i = 0; i < g.count; ++i) {
        const Eigen::Vector3f& c = palette_.part_colors[part_labels_[i]];
        for (int ch = 0; ch < 3; ++ch)
            target_sh_[(i * K) * 3 + ch] = static_cast<float>((c[ch] - 0.5) / io::kShC0);
    }
    splat::GaussianView t = g;
    t.sh = target_sh_.data();
    splat::Render(t, camera, options, nullptr, out);
}

void PaletteGuidance::Evaluate(const GuidanceRequest& request, GuidanceResult* result) {
    if (!request.gaussians || !request.render_options)
        throw Error("palette guidance: the request lacks the Gaussians");
    const int B = static_cast<int>(request.views.size());
    result->grad_rgb.resize(B);
    result->grad_depth.clear();
    result->loss.assign(B, 0.0);
    double mse_sum = 0;
    for (int b = 0; b < B; ++b) {
        const GuidanceView& gv = request.views[b];
        RenderTarget(*request.gaussians, gv.view->camera, *request.render_options, &target_);
        const int64_t n = int64_t{target_.width} * target_.height * 3;
        std::vector<float>& grad = result->grad_rgb[b];
        grad.resize(n);
        double se = 0;
        const double scale = 2.0 / double(n) / B;  // L = mean (x − target)², averaged over the batch
        for (int64_t i = 0; i < n; ++i) {
            const double d = gv.rgb[i] - target_.rgb[i];
            se += d * d;
            grad[i] = static_cast<float>(scale * d);
        }
        result->loss[b] = se / double(n);
        mse_sum += se / double(n);
    }
    result->diagnostics["mse"] = B ? mse_sum / B : 0;
}

}  // namespace gh::refine
