#include "motion/synthetic.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "io/error.h"

namespace gh::motion {
namespace {

using Offsets = std::array<Eigen::Vector3d, body::kNumSmplJoints>;

struct Subject {
    const char* text;
    char gender;  // m, f, n
};
// Generic subjects, and role / appearance subjects that partparse moves to `appearance`.
const Subject kSubjects[] = {{"a person", 'n'}, {"someone", 'n'},  {"the person", 'n'}, {"a man", 'm'},
                             {"the man", 'm'},  {"a woman", 'f'},  {"the woman", 'f'},  {"he", 'm'},
                             {"she", 'f'},      {"a dancer", 'n'}, {"a boy", 'm'},      {"a girl", 'f'}};
const Subject kRoles[] = {{"Spiderman", 'm'},
                          {"Iron Man", 'm'},
                          {"Batman", 'm'},
                          {"a knight", 'm'},
                          {"a robot", 'n'},
                          {"a soldier", 'n'},
                          {"a ballerina", 'f'},
                          {"an old woman in a red coat", 'f'},
                          {"a tall man in a blue shirt", 'm'},
                          {"a young woman wearing a green dress", 'f'},
                          {"a little girl in a yellow raincoat", 'f'},
                          {"a boxer", 'n'},
                          {"a cowboy", 'm'},
                          {"an astronaut", 'n'}};

enum Tense { kPresent, kProgressive, kPast, kImperative };
enum Form { kBase, kThird, kIng, kPastForm };

bool TouchesLegs(const std::vector<int>& parts) {
    for (int p : parts) {
        if (p == body::kLeftLeg || p == body::kRightLeg) return true;
    }
    return false;
}

struct Clause {
    ClauseAction action;
    std::vector<int> parts;
};

class Generator {
  public:
    explicit Generator(const ActionInventory& inv) : inv_(inv) {
        for (size_t i = 0; i < inv.couplings.size(); ++i)
            by_trigger_[inv.couplings[i].trigger].push_back(int(i));
        for (int i = 0; i < int(inv.primitives.size()); ++i) {
            if (!inv.primitives[i].rest) {
                by_part_[inv.primitives[i].part].push_back(i);
                actions_.push_back({false, i});
            }
        }
        for (int i = 0; i < int(inv.compositions.size()); ++i) {
            if (inv.compositions[i].name == "stand_still") {
                stand_still_ = i;
                continue;
            }
            comps_.push_back(i);
            actions_.push_back({true, i});
        }
        for (size_t a = 0; a < actions_.size(); ++a) {
            for (size_t b = a + 1; b < actions_.size(); ++b) {
                const auto pa = PartsOf(actions_[a]), pb = PartsOf(actions_[b]);
                if (!Compatible(pa, pb)) continue;
                const int s = HeldoutSplitOfPair(inv, actions_[a], actions_[b]);
                if (s != kTrain) heldout_pairs_[s].push_back({actions_[a], actions_[b]});
            }
        }
    }

    PoseSample Generate(uint64_t seed, int split, int64_t index) const {
        for (int attempt = 0; attempt < 200; ++attempt) {
            Rng rng = SampleStream(seed, split, index, attempt);
            PoseSample s;
            if (TryGenerate(rng, split, index, &s)) return s;
        }
        throw Error("motiongen corpus: could not draw sample " + std::to_string(index) + " of the " +
                    kSplitNames[split] + " split (the inventory leaves no valid combination)");
    }

  private:
    std::vector<int> PartsOf(const ClauseAction& a) const {
        std::vector<int> parts;
        if (!a.composition) return {inv_.primitives[a.index].part};
        const Composition& c = inv_.compositions[a.index];
        for (int p = 0; p < body::kNumParts; ++p) {
            if (c.parts[p] != inv_.rest[p]) parts.push_back(p);
        }
        return parts;
    }
    static bool Compatible(const std::vector<int>& a, const std::vector<int>& b) {
        for (int p : a) {
            if (std::find(b.begin(), b.end(), p) != b.end()) return false;
        }
        return !(TouchesLegs(a) && TouchesLegs(b));  // one clause moves the legs: the other leg supports
    }
    bool Fits(const std::vector<Clause>& plan, const std::vector<int>& parts) const {
        for (const auto& c : plan) {
            if (!Compatible(c.parts, parts)) return false;
        }
        return true;
    }
    // A random primitive on a part the plan leaves free; false when none fits.
    bool AddPrimitive(Rng& rng, std::vector<Clause>* plan) const {
        for (int tries = 0; tries < 12; ++tries) {
            const int part = rng.Below(body::kNumParts);
            const auto& list = by_part_[part];
            const int prim = list[rng.Below(int(list.size()))];
            if (!Fits(*plan, {part})) continue;
            plan->push_back({{false, prim}, {part}});
            return true;
        }
        return false;
    }

    bool TryGenerate(Rng& rng, int split, int64_t index, PoseSample* s) const {
        s->split = split;
        const bool force_phrasing = split == kTest && index % 2 == 0;
        std::vector<Clause> plan;
        if (split == kVal || (split == kTest && !force_phrasing)) {
            const auto& pairs = heldout_pairs_[split];
            const auto& pair = pairs[rng.Below(int(pairs.size()))];
            plan.push_back({pair.first, PartsOf(pair.first)});
            plan.push_back({pair.second, PartsOf(pair.second)});
            if (rng.Chance(0.3)) AddPrimitive(rng, &plan);
        } else {
            const double r = rng.Uniform();
            if (r < 0.05 && stand_still_ >= 0) {
                plan.push_back({{true, stand_still_}, PartsOf({true, stand_still_})});
                for (int p = 0; p < body::kNumParts; ++p) plan.back().parts.push_back(p);
            } else if (r < 0.32) {
                const int c = comps_[rng.Below(int(comps_.size()))];
                plan.push_back({{true, c}, PartsOf({true, c})});
                if (rng.Chance(0.45)) AddPrimitive(rng, &plan);
            } else {
                const double k = rng.Uniform();
                const int n = k < 0.4 ? 1 : k < 0.8 ? 2 : 3;
                for (int i = 0; i < n; ++i) AddPrimitive(rng, &plan);
                if (plan.empty()) return false;
            }
        }
        // Shuffle the clause order (Fisher–Yates on the sample's stream).
        for (int i = int(plan.size()) - 1; i > 0; --i) std::swap(plan[i], plan[rng.Below(i + 1)]);

        bool has_val = false, has_test = false;
        for (size_t a = 0; a < plan.size(); ++a) {
            for (size_t b = a + 1; b < plan.size(); ++b) {
                const int h = HeldoutSplitOfPair(inv_, plan[a].action, plan[b].action);
                has_val = has_val || h == kVal;
                has_test = has_test || h == kTest;
            }
        }
        if (split == kTrain && (has_val || has_test)) return false;
        if (split == kVal && (!has_val || has_test)) return false;
        if (split == kTest && (has_val || (!force_phrasing && !has_test))) return false;
        s->heldout = (force_phrasing ? kHeldoutPhrasing : 0) | (has_test ? kHeldoutCombination : 0);

        // Per-part actions and ground-truth part texts.
        s->actions = inv_.rest;
        s->part_texts.fill("do nothing");
        std::vector<const std::string*> templates(plan.size());
        std::vector<Side> sides(plan.size());
        for (size_t i = 0; i < plan.size(); ++i) {
            const bool heldout = force_phrasing && i == 0;
            if (plan[i].action.composition) {
                const Composition& c = inv_.compositions[plan[i].action.index];
                const auto& list =
                    heldout && !c.heldout_templates.empty() ? c.heldout_templates : c.phrasing_templates;
                templates[i] = &list[rng.Below(int(list.size()))];
                sides[i] = c.side;
                s->composition = c.id;
                for (int p = 0; p < body::kNumParts; ++p) {
                    if (c.parts[p] == inv_.rest[p]) continue;
                    s->actions[p] = c.parts[p];
                    s->part_texts[p] = inv_.primitives[c.parts[p]].phrasings.front();
                }
            } else {
                const Primitive& pr = inv_.primitives[plan[i].action.index];
                const auto& list =
                    heldout && !pr.heldout_templates.empty() ? pr.heldout_templates : pr.phrasing_templates;
                const int k = rng.Below(int(list.size()));
                templates[i] = &list[k];
                sides[i] = pr.side;
                s->actions[pr.part] = plan[i].action.index;
                s->part_texts[pr.part] = ExpandTemplate(list[k], pr.side, "the");
            }
        }

        // Sometimes an explicit rest ("with the arms at the sides"): those parts stay "do nothing" and take
        // no coupling either.
        std::array<bool, body::kNumParts> explicit_rest{};
        const std::string* with_rest = nullptr;
        if (rng.Chance(0.15) && s->composition != "body.stand_still") {
            std::vector<std::pair<const std::string*, std::vector<int>>> options;
            auto at_rest = [&](int p) { return s->actions[p] == inv_.rest[p]; };
            auto add = [&](const std::vector<std::string>& list, std::vector<int> parts) {
                for (const auto& w : list) options.push_back({&w, parts});
            };
            const Primitive& arm = inv_.primitives[inv_.rest[body::kLeftArm]];
            const Primitive& leg = inv_.primitives[inv_.rest[body::kLeftLeg]];
            if (at_rest(1) && at_rest(2)) add(arm.both_with_templates, {1, 2});
            if (at_rest(4) && at_rest(5)) add(leg.both_with_templates, {4, 5});
            for (int p : {0, 3}) {
                if (at_rest(p)) add(inv_.primitives[inv_.rest[p]].with_templates, {p});
            }
            if (!options.empty()) {
                const auto& o = options[rng.Below(int(options.size()))];
                with_rest = o.first;
                for (int p : o.second) explicit_rest[p] = true;
            }
        }

        // Couplings: offsets on the parts at rest that the triggers imply.
        Offsets offsets;
        for (auto& o : offsets) o.setZero();
        std::vector<std::string> triggers;
        for (int p = 0; p < body::kNumParts; ++p) triggers.push_back(inv_.primitives[s->actions[p]].id);
        if (!s->composition.empty()) triggers.push_back(s->composition);
        for (const auto& t : triggers) {
            auto it = by_trigger_.find(t);
            if (it == by_trigger_.end()) continue;
            for (int ci : it->second) {
                const Coupling& c = inv_.couplings[ci];
                if (c.once && std::find(s->couplings.begin(), s->couplings.end(), c.id) != s->couplings.end())
                    continue;
                bool applied = false;
                for (const auto& d : c.joints) {
                    const Eigen::Vector3d v =
                        d.mean + d.spread.cwiseProduct(
                                     Eigen::Vector3d(rng.Symmetric(), rng.Symmetric(), rng.Symmetric()));
                    const int owner = body::kSmplJointPart[d.joint];
                    if (s->actions[owner] != inv_.rest[owner] || explicit_rest[owner]) continue;
                    offsets[d.joint] += v;
                    applied = true;
                }
                if (applied) s->couplings.push_back(c.id);
            }
        }
        for (int p = 0; p < body::kNumParts; ++p) SamplePart(inv_, p, s->actions[p], rng, &offsets, s);
        for (auto& b : s->betas) b = static_cast<float>(std::clamp(0.6 * rng.Normal(), -1.5, 1.5));

        s->text = Sentence(rng, plan, templates, sides, with_rest);
        return true;
    }

    std::string Conjugate(const std::string& templ, Side side, const std::string& poss, Form form) const {
        std::string t = ExpandTemplate(templ, side, poss);
        const size_t sp = t.find(' ');
        const std::string verb = t.substr(0, sp);
        const std::string rest = sp == std::string::npos ? "" : t.substr(sp);
        if (form == kBase || verb == "with") return t;
        auto it = inv_.verbs.find(verb);
        if (it == inv_.verbs.end()) return t;
        const int k = form == kThird ? 0 : form == kIng ? 1 : 2;
        return it->second[k] + rest;
    }

    std::string Sentence(Rng& rng, const std::vector<Clause>& plan,
                         const std::vector<const std::string*>& templates, const std::vector<Side>& sides,
                         const std::string* with_rest) const {
        const double t = rng.Uniform();
        const Tense tense = t < 0.5 ? kPresent : t < 0.68 ? kProgressive : t < 0.83 ? kPast : kImperative;
        std::string subject, poss = "the";
        if (tense != kImperative) {
            const Subject& sub = rng.Chance(0.2) ? kRoles[rng.Below(int(std::size(kRoles)))]
                                                 : kSubjects[rng.Below(int(std::size(kSubjects)))];
            subject = sub.text;
            if (rng.Chance(0.5)) poss = sub.gender == 'm' ? "his" : sub.gender == 'f' ? "her" : "their";
        } else {
            poss = "your";
        }
        const Form main = tense == kPresent       ? kThird
                          : tense == kProgressive ? kIng
                          : tense == kPast        ? kPastForm
                                                  : kBase;
        const Form also = tense == kProgressive ? kIng : main;  // the form after "and"
        std::vector<std::string> c;
        for (size_t i = 0; i < plan.size(); ++i)
            c.push_back(Conjugate(*templates[i], sides[i], poss, i == 0 ? main : also));
        auto ing = [&](size_t i) { return Conjugate(*templates[i], sides[i], poss, kIng); };
        std::string body = c[0];
        if (plan.size() == 2) {
            const int j = rng.Below(3);
            body += j == 0 ? " and " + c[1] : j == 1 ? " while " + ing(1) : ", " + ing(1);
        } else if (plan.size() == 3) {
            const int j = rng.Below(3);
            body += j == 0   ? ", " + c[1] + " and " + c[2]
                    : j == 1 ? " and " + c[1] + " while " + ing(2)
                             : ", " + c[1] + ", and " + c[2];
        }
        if (with_rest) body += " " + ExpandTemplate(*with_rest, Side::kNone, poss);
        std::string text =
            tense == kImperative ? body : subject + (tense == kProgressive ? " is " : " ") + body;
        if (rng.Chance(0.3) && text[0] >= 'a' && text[0] <= 'z') text[0] = char(text[0] - 'a' + 'A');
        if (rng.Chance(0.4)) text += ".";
        return text;
    }

    const ActionInventory& inv_;
    std::map<std::string, std::vector<int>> by_trigger_;
    std::array<std::vector<int>, body::kNumParts> by_part_;
    std::vector<ClauseAction> actions_;
    std::vector<int> comps_;
    int stand_still_ = -1;
    std::array<std::vector<std::pair<ClauseAction, ClauseAction>>, 3> heldout_pairs_;
};

uint64_t Fnv1a(const std::string& s) {
    uint64_t h = 1469598103934665603ull;
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    return h;
}

std::string ClauseName(const ActionInventory& inv, const ClauseAction& a, bool mirrored) {
    if (a.composition) {
        const Composition& c = inv.compositions[a.index];
        return mirrored ? inv.compositions[c.mirror].id : c.id;
    }
    const Primitive& p = inv.primitives[a.index];
    return mirrored ? inv.primitives[p.mirror].id : p.id;
}

}  // namespace

uint64_t Mix64(uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

uint64_t Rng::Next() {
    state_ += 0x9e3779b97f4a7c15ull;
    return Mix64(state_);
}

double Rng::Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }

double Rng::Normal() {
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

Rng SampleStream(uint64_t seed, int split, int64_t index, int attempt) {
    uint64_t h = Mix64(seed ^ 0x6a09e667f3bcc909ull);
    h = Mix64(h ^ (static_cast<uint64_t>(split) * 0x9e3779b97f4a7c15ull));
    h = Mix64(h ^ static_cast<uint64_t>(index));
    h = Mix64(h ^ (static_cast<uint64_t>(attempt) << 48));
    return Rng(h);
}

int HeldoutSplitOfPair(const ActionInventory& inv, const ClauseAction& a, const ClauseAction& b) {
    // Mirror-invariant: a pair and its mirror image are held out together, so no mirror leaks into train.
    std::string k[2];
    for (int m = 0; m < 2; ++m) {
        std::string x = ClauseName(inv, a, m == 1), y = ClauseName(inv, b, m == 1);
        if (y < x) std::swap(x, y);
        k[m] = x + "+" + y;
    }
    const uint64_t bucket = Fnv1a(std::min(k[0], k[1])) % 14;
    return bucket == 0 ? kVal : bucket == 7 ? kTest : kTrain;
}

void SamplePart(const ActionInventory& inv, int part, int primitive, Rng& rng, const Offsets* offsets,
                PoseSample* sample) {
    const Primitive& prim = inv.primitives[primitive];
    const Primitive& def = inv.primitives[prim.definition];
    const Primitive& rest = inv.primitives[inv.primitives[inv.rest[part]].definition];
    const bool mirror = prim.mirrored;
    const int def_part =
        mirror && (part == body::kRightArm || part == body::kRightLeg) ? MirrorPart(part) : part;
    for (int j : PartJoints(def_part)) {
        const JointDistribution* d = nullptr;
        for (const auto& x : def.joints) {
            if (x.joint == j) d = &x;
        }
        if (!d) {
            for (const auto& x : rest.joints) {
                if (x.joint == j) d = &x;
            }
        }
        Eigen::Vector3d e = d->mean;
        for (int c = 0; c < 3; ++c) e[c] += d->spread[c] * rng.Symmetric();
        const int target = mirror ? MirrorJoint(j) : j;
        if (offsets) e += mirror ? MirrorRotation((*offsets)[target]) : (*offsets)[target];
        const JointLimits& lim = inv.limits[j];
        e = e.cwiseMax(lim.lo).cwiseMin(lim.hi);
        Eigen::Vector3d aa = EulerToAxisAngle(e);
        if (mirror) {
            aa = MirrorRotation(aa);
            e = MirrorRotation(e);
        }
        for (int c = 0; c < 3; ++c) {
            sample->pose[3 * target + c] = static_cast<float>(aa[c]);
            sample->euler[3 * target + c] = e[c];
        }
    }
}

PoseSample SampleIsolated(const ActionInventory& inv, int primitive, Rng& rng) {
    PoseSample s;
    s.actions = inv.rest;
    s.actions[inv.primitives[primitive].part] = primitive;
    for (int p = 0; p < body::kNumParts; ++p) SamplePart(inv, p, s.actions[p], rng, nullptr, &s);
    return s;
}

PoseSample GenerateSample(const ActionInventory& inv, uint64_t seed, int split, int64_t index) {
    return Generator(inv).Generate(seed, split, index);
}

std::vector<PoseSample> GenerateSplit(const ActionInventory& inv, uint64_t seed, int split, int64_t count) {
    const Generator gen(inv);
    std::vector<PoseSample> out(static_cast<size_t>(count));
    tbb::parallel_for(tbb::blocked_range<int64_t>(0, count, 256), [&](const tbb::blocked_range<int64_t>& r) {
        for (int64_t i = r.begin(); i < r.end(); ++i)
            out[static_cast<size_t>(i)] = gen.Generate(seed, split, i);
    });
    return out;
}

}  // namespace gh::motion
