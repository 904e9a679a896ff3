// `--guide palette`: no model. Colour words in the appearance text ("a red shirt, blue jeans", "Spiderman",
// "a woman in green") become target colours per body part, from a small curated table
// (data/refine/palette.json), and the loop fits the Gaussians' colours to their own geometry rendered in
// those part colours. It is the embedded default that works without a model server — a deterministic
// colouring, not a diffusion prior.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "refine/guidance.h"

namespace gh::refine {

struct Palette {
    std::array<Eigen::Vector3f, 6>
        part_colors;                   // P order (head, left_arm, right_arm, torso, left_leg, right_leg)
    std::vector<std::string> matched;  // the phrases that set colours, for the log ("red shirt")
};

// Reads the table (explicit path, else $GH_PALETTE, else data/refine/palette.json) and applies, in order: the
// defaults, a costume ("spiderman"), "in <colour>" for the whole outfit, then "<colour> <garment>" pairs.
// Throws InputError naming the table file for a malformed table.
Palette PaletteFromText(const std::string& text, const std::string& table_path = "");

class PaletteGuidance : public Guidance {
  public:
    // `part_labels`: the Gaussians' `part` (P order); required.
    PaletteGuidance(Palette palette, std::vector<uint8_t> part_labels);
    std::string Name() const override { return "palette"; }
    bool UsesTimesteps() const override { return false; }
    void Evaluate(const GuidanceRequest& request, GuidanceResult* result) override;
    const Palette& palette() const { return palette_; }
    // The target of one view: the request's Gaussians with every colour replaced by its part's colour.
    void RenderTarget(const splat::GaussianView& gaussians, const splat::Camera& camera,
                      const splat::RenderOptions& options, splat::RenderOutput* out);

  private:
    Palette palette_;
    std::vector<uint8_t> part_labels_;
    std::vector<float> target_sh_;
    splat::RenderOutput target_;
};

}  // namespace gh::refine
