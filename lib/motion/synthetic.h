// The embedded choreography corpus: (sentence, six part texts, SMPL pose) triples generated from the action
// inventory, with the couplings only the whole text implies, natural sentence variety and generalisation
// splits. Every sample comes from its own random stream derived from (seed, split, index), so a corpus is
// bit-reproducible from the seed and independent of the thread count and of the other samples.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "motion/inventory.h"
#include "motion/pose.h"

namespace gh::motion {

// splitmix64 as a counter-based stream: state advances by the golden gamma, output is the splitmix finaliser.
class Rng {
  public:
    explicit Rng(uint64_t state) : state_(state) {}
    uint64_t Next();
    double Uniform();                                 // [0, 1)
    double Symmetric() { return 2 * Uniform() - 1; }  // [-1, 1)
    int Below(int n) { return static_cast<int>(Next() % static_cast<uint64_t>(n)); }
    bool Chance(double p) { return Uniform() < p; }
    double Normal();  // Box–Muller, one value per call

  private:
    uint64_t state_;
};
uint64_t Mix64(uint64_t x);
// The stream of sample `index` of `split`, attempt `attempt` (rejection sampling), for `seed`.
Rng SampleStream(uint64_t seed, int split, int64_t index, int attempt = 0);

enum Split { kTrain = 0, kVal = 1, kTest = 2 };
constexpr std::array<const char*, 3> kSplitNames = {"train", "val", "test"};
// Held-out flags of a sample.
constexpr uint8_t kHeldoutPhrasing = 1;     // a phrasing never used in train/val
constexpr uint8_t kHeldoutCombination = 2;  // a pair of actions never seen together in train

struct PoseSample {
    std::array<float, body::kSmplPoseDim> pose{};    // axis-angle, DESIGN §3 joint order
    std::array<double, body::kSmplPoseDim> euler{};  // the Euler angles (degrees) each joint was built from
    std::array<float, 10> betas{};
    std::array<int, body::kNumParts> actions{};           // primitive index per part
    std::string composition;                              // composition id, or empty
    std::string text;                                     // the sentence
    std::array<std::string, body::kNumParts> part_texts;  // ground truth ("do nothing" at rest)
    int split = kTrain;
    uint8_t heldout = 0;
    std::vector<std::string> couplings;  // ids of the couplings applied
};

// One clause action: a primitive (per part) or a composition.
struct ClauseAction {
    bool composition = false;
    int index = 0;
};

// The canonical, mirror-invariant name of a pair of clause actions, and which split holds it out:
// kTrain (not held out), kVal or kTest.
int HeldoutSplitOfPair(const ActionInventory& inv, const ClauseAction& a, const ClauseAction& b);

// Samples one part's joints for primitive `primitive` (of that part) into `sample` (pose and euler), adding
// `offsets` (world-side Euler degrees per joint, may be null) before clamping to the limits. Right-side parts
// and mirrored primitives are sampled from their definition and mirrored, so a mirror pair fed the same
// stream gives exactly mirrored joints.
void SamplePart(const ActionInventory& inv, int part, int primitive, Rng& rng,
                const std::array<Eigen::Vector3d, body::kNumSmplJoints>* offsets, PoseSample* sample);

// A pose with `primitive` on its part and every other part at rest, no couplings (for predicates).
PoseSample SampleIsolated(const ActionInventory& inv, int primitive, Rng& rng);

struct SyntheticOptions {
    uint64_t seed = 0;
    int64_t count = 0;
    int split = kTrain;  // which split's stream
};

// Sample `index` of a split (deterministic in (seed, split, index)).
PoseSample GenerateSample(const ActionInventory& inv, uint64_t seed, int split, int64_t index);

// Fills `out` with samples [0, count) of the split, in parallel (TBB).
std::vector<PoseSample> GenerateSplit(const ActionInventory& inv, uint64_t seed, int split, int64_t count);

}  // namespace gh::motion
