// The result of splitting a prompt into the six body-part descriptions of seed 000 (DESIGN §1, §3).
#pragma once

#include <array>
#include <string>

namespace gh::parse {

inline constexpr int kNumParts = 6;
// DESIGN §3 part order, used for `part_names` and every (…, 6) array.
inline constexpr std::array<const char*, kNumParts> kPartNames = {"head",  "left_arm", "right_arm",
                                                                  "torso", "left_leg", "right_leg"};
inline constexpr const char* kDoNothing = "do nothing";

// Index of a part name in kPartNames, or -1.
int PartIndex(const std::string& name);

struct ParsedPrompt {
    std::string prompt;      // the input as given
    std::string text;        // generalised motion text: "a person kicks with the left leg"
    std::string appearance;  // role / costume words removed from the motion text ("Iron Man"), may be empty
    std::array<std::string, kNumParts> part_texts;  // "do nothing" for parts the text does not move
    std::string object;                             // held object ("axe"), empty if none
    std::string contact_part;                       // "right hand", empty if no object
    std::string backend;                            // "rules" or "llm"
};

}  // namespace gh::parse
