#include "parse/parts.h"

namespace gh::parse {

int PartIndex(const std::string& name) {
    for (int i = 0; i < kNumParts; ++i) {
        if (name == kPartNames[i]) return i;
    }
    return -1;
}

}  // namespace gh::parse
