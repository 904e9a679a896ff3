#include "motion/inventory.h"

#include <nlohmann/json.hpp>

#include "io/data_path.h"
#include "io/error.h"
#include "io/file.h"
#include "motion/pose.h"

namespace gh::motion {
namespace {

using nlohmann::json;

std::string ReplaceAll(std::string s, const std::string& from, const std::string& to) {
    for (size_t pos = 0; (pos = s.find(from, pos)) != std::string::npos; pos += to.size())
        s.replace(pos, from.size(), to);
    return s;
}

class Reader {
  public:
    explicit Reader(std::string source) : source_(std::move(source)) {}
    [[noreturn]] void Fail(const std::string& path, const std::string& message) const {
        throw InputError(source_, path, message);
    }
    const json& Field(const json& obj, const std::string& key, const std::string& path) const {
        if (!obj.is_object()) Fail(path, "is not an object");
        auto it = obj.find(key);
        if (it == obj.end()) Fail(path + "." + key, "is missing");
        return *it;
    }
    std::string String(const json& obj, const std::string& key, const std::string& path) const {
        const json& v = Field(obj, key, path);
        if (!v.is_string()) Fail(path + "." + key, "is not a string");
        return v.get<std::string>();
    }
    std::vector<std::string> Strings(const json& obj, const std::string& key, const std::string& path,
                                     bool required) const {
        if (!obj.contains(key)) {
            if (required) Fail(path + "." + key, "is missing");
            return {};
        }
        const json& v = obj.at(key);
        if (!v.is_array()) Fail(path + "." + key, "is not a list of strings");
        std::vector<std::string> out;
        for (size_t i = 0; i < v.size(); ++i) {
            if (!v[i].is_string() || v[i].get<std::string>().empty())
                Fail(path + "." + key + "[" + std::to_string(i) + "]", "is not a non-empty string");
            out.push_back(v[i].get<std::string>());
        }
        if (required && out.empty()) Fail(path + "." + key, "is empty");
        return out;
    }
    Eigen::Vector3d Vec3(const json& v, const std::string& path) const {
        if (!v.is_array() || v.size() != 3) Fail(path, "is not a list of 3 numbers");
        Eigen::Vector3d out;
        for (int i = 0; i < 3; ++i) {
            if (!v[i].is_number()) Fail(path, "is not a list of 3 numbers");
            out[i] = v[i].get<double>();
        }
        return out;
    }
    std::vector<JointDistribution> Joints(const json& obj, const std::string& path) const {
        if (!obj.is_object()) Fail(path, "is not an object of joints");
        std::vector<JointDistribution> out;
        for (auto it = obj.begin(); it != obj.end(); ++it) {
            const std::string p = path + "." + it.key();
            JointDistribution d;
            d.joint = SmplJointIndex(it.key());
            if (d.joint < 0) Fail(p, "is not an SMPL joint name");
            d.mean = Vec3(Field(it.value(), "mean", p), p + ".mean");
            d.spread = Vec3(Field(it.value(), "spread", p), p + ".spread");
            if ((d.spread.array() < 0).any()) Fail(p + ".spread", "is negative");
            out.push_back(d);
        }
        return out;
    }

  private:
    std::string source_;
};

JointDistribution MirrorDistribution(const JointDistribution& d) {
    JointDistribution m = d;
    m.joint = MirrorJoint(d.joint);
    m.mean = MirrorRotation(d.mean);
    return m;
}

std::vector<std::string> ExpandAll(const std::vector<std::string>& templates, Side side) {
    std::vector<std::string> out;
    for (const auto& t : templates) out.push_back(ExpandTemplate(t, side, "the"));
    return out;
}

// Each template's first word must be a verb of the table (sentences conjugate it); "with …" phrases are kept.
void CheckVerbs(const Reader& r, const ActionInventory& inv, const std::vector<std::string>& templates,
                const std::string& path) {
    for (size_t i = 0; i < templates.size(); ++i) {
        const std::string verb = templates[i].substr(0, templates[i].find(' '));
        if (!inv.verbs.count(verb))
            r.Fail(path + "[" + std::to_string(i) + "]",
                   "starts with '" + verb + "', which is not in 'verbs'");
    }
}

}  // namespace

const char* SideName(Side side) { return side == Side::kLeft ? "left" : side == Side::kRight ? "right" : ""; }

const std::vector<int>& PartJoints(int part) {
    static const std::array<std::vector<int>, body::kNumParts> joints = {std::vector<int>{12, 15},
                                                                         std::vector<int>{13, 16, 18, 20, 22},
                                                                         std::vector<int>{14, 17, 19, 21, 23},
                                                                         std::vector<int>{0, 3, 6, 9},
                                                                         std::vector<int>{1, 4, 7, 10},
                                                                         std::vector<int>{2, 5, 8, 11}};
    return joints.at(part);
}

int MirrorJoint(int joint) {
    static const std::array<int, body::kNumSmplJoints> m = {0,  2,  1,  3,  5,  4,  6,  8,  7,  9,  11, 10,
                                                            12, 14, 13, 15, 17, 16, 19, 18, 21, 20, 23, 22};
    return m.at(joint);
}

int MirrorPart(int part) {
    static const std::array<int, body::kNumParts> m = {0, 2, 1, 3, 5, 4};
    return m.at(part);
}

int SmplJointIndex(const std::string& name) {
    for (int j = 0; j < body::kNumSmplJoints; ++j) {
        if (name == body::kSmplJointNames[j]) return j;
    }
    return -1;
}

std::string ExpandTemplate(const std::string& templ, Side side, const std::string& poss) {
    std::string s = templ;
    if (side != Side::kNone) {
        s = ReplaceAll(s, "{side}", SideName(side));
        s = ReplaceAll(s, "{other}", SideName(side == Side::kLeft ? Side::kRight : Side::kLeft));
    }
    return ReplaceAll(s, "{poss}", poss);
}

int ActionInventory::FindPrimitive(const std::string& id) const {
    for (size_t i = 0; i < primitives.size(); ++i) {
        if (primitives[i].id == id) return static_cast<int>(i);
    }
    return -1;
}

int ActionInventory::FindComposition(const std::string& id) const {
    for (size_t i = 0; i < compositions.size(); ++i) {
        if (compositions[i].id == id) return static_cast<int>(i);
    }
    return -1;
}

ActionInventory ParseActionInventory(const std::string& text, const std::string& source) {
    const Reader r(source);
    json doc;
    try {
        doc = json::parse(text);
    } catch (const json::parse_error& e) {
        r.Fail("", std::string("is not valid JSON: ") + e.what());
    }
    if (!doc.is_object()) r.Fail("", "is not a JSON object");
    if (r.String(doc, "format", "") != "gh-actions 1") r.Fail("format", "is not 'gh-actions 1'");
    ActionInventory inv;
    inv.source = source;

    const json& limits = r.Field(doc, "joint_limits", "");
    std::array<bool, body::kNumSmplJoints> have{};
    for (auto it = limits.begin(); it != limits.end(); ++it) {
        const std::string p = "joint_limits." + it.key();
        const int j = SmplJointIndex(it.key());
        if (j < 0) r.Fail(p, "is not an SMPL joint name");
        if (!it.value().is_array() || it.value().size() != 3) r.Fail(p, "is not [[lo,hi],[lo,hi],[lo,hi]]");
        JointLimits l;
        for (int c = 0; c < 3; ++c) {
            const json& range = it.value()[c];
            if (!range.is_array() || range.size() != 2 || !range[0].is_number() || !range[1].is_number())
                r.Fail(p, "is not [[lo,hi],[lo,hi],[lo,hi]]");
            l.lo[c] = range[0].get<double>();
            l.hi[c] = range[1].get<double>();
            if (l.lo[c] > l.hi[c]) r.Fail(p, "has lo > hi");
        }
        inv.limits[j] = l;
        have[j] = true;
        // The right side's limits are the mirror of the left's.
        const int m = MirrorJoint(j);
        if (m != j) {
            JointLimits ml;
            ml.lo = {l.lo.x(), -l.hi.y(), -l.hi.z()};
            ml.hi = {l.hi.x(), -l.lo.y(), -l.lo.z()};
            inv.limits[m] = ml;
            have[m] = true;
        }
    }

    const json& verbs = r.Field(doc, "verbs", "");
    if (!verbs.is_object()) r.Fail("verbs", "is not an object");
    for (auto it = verbs.begin(); it != verbs.end(); ++it) {
        if (!it.value().is_array() || it.value().size() != 3)
            r.Fail("verbs." + it.key(), "is not [third, ing, past]");
        std::array<std::string, 3> f;
        for (int i = 0; i < 3; ++i) {
            if (!it.value()[i].is_string()) r.Fail("verbs." + it.key(), "is not [third, ing, past]");
            f[i] = it.value()[i].get<std::string>();
        }
        inv.verbs[it.key()] = f;
    }

    const json& prims = r.Field(doc, "primitives", "");
    if (!prims.is_array()) r.Fail("primitives", "is not a list");
    inv.rest.fill(-1);
    for (size_t i = 0; i < prims.size(); ++i) {
        const std::string p = "primitives[" + std::to_string(i) + "]";
        const json& e = prims[i];
        Primitive def;
        def.base_id = r.String(e, "id", p);
        const std::string part = r.String(e, "part", p);
        const bool mirror = r.Field(e, "mirror", p).is_boolean() && r.Field(e, "mirror", p).get<bool>();
        def.joints = r.Joints(r.Field(e, "joints", p), p + ".joints");
        def.phrasing_templates = r.Strings(e, "phrasings", p, true);
        def.heldout_templates = r.Strings(e, "heldout_phrasings", p, false);
        def.with_templates = r.Strings(e, "with_phrasings", p, false);
        def.both_with_templates = r.Strings(e, "both_with_phrasings", p, false);
        def.predicate = e.value("predicate", "");
        def.rest = def.base_id == "rest";
        CheckVerbs(r, inv, def.phrasing_templates, p + ".phrasings");
        CheckVerbs(r, inv, def.heldout_templates, p + ".heldout_phrasings");
        const bool sided_id = def.base_id.find("{side}") != std::string::npos;

        int def_part;
        if (part == "head")
            def_part = body::kHead;
        else if (part == "torso")
            def_part = body::kTorso;
        else if (part == "arm")
            def_part = body::kLeftArm;
        else if (part == "leg")
            def_part = body::kLeftLeg;
        else
            r.Fail(p + ".part", "is '" + part + "', expected head, arm, torso or leg");
        const bool limb = def_part == body::kLeftArm || def_part == body::kLeftLeg;
        if (limb && !mirror) r.Fail(p + ".mirror", "must be true for arm and leg primitives");
        if (!limb && mirror != sided_id)
            r.Fail(p + ".id", "a mirrored head/torso primitive needs {side} in its id");
        for (const auto& d : def.joints) {
            if (body::kSmplJointPart[d.joint] != def_part)
                r.Fail(p + ".joints." + body::kSmplJointNames[d.joint],
                       "is not a joint of the part (left side)");
        }

        for (int variant = 0; variant < (mirror ? 2 : 1); ++variant) {
            Primitive v = def;
            v.mirrored = variant == 1;
            v.part = limb && v.mirrored ? MirrorPart(def_part) : def_part;
            v.side = mirror ? (v.mirrored ? Side::kRight : Side::kLeft) : Side::kNone;
            v.name = ExpandTemplate(def.base_id, v.side, "the");
            v.id = std::string(body::kPartNames[v.part]) + "." + v.name;
            v.phrasings = ExpandAll(v.phrasing_templates, v.side);
            v.heldout_phrasings = ExpandAll(v.heldout_templates, v.side);
            v.with_phrasings = ExpandAll(v.with_templates, v.side);
            v.both_with_phrasings = ExpandAll(v.both_with_templates, Side::kNone);
            v.definition = static_cast<int>(inv.primitives.size()) - variant;
            v.mirror = static_cast<int>(inv.primitives.size()) + (mirror ? (variant == 0 ? 1 : -1) : 0);
            if (inv.FindPrimitive(v.id) >= 0) r.Fail(p + ".id", "'" + v.id + "' is defined twice");
            if (v.rest) inv.rest[v.part] = static_cast<int>(inv.primitives.size());
            inv.primitives.push_back(std::move(v));
        }
    }
    for (int part = 0; part < body::kNumParts; ++part) {
        if (inv.rest[part] < 0)
            r.Fail("primitives", std::string("has no rest entry for ") + body::kPartNames[part]);
        const Primitive& rest = inv.primitives[inv.rest[part]];
        for (int j : PartJoints(rest.mirrored ? MirrorPart(part) : part)) {
            bool found = false;
            for (const auto& d : rest.joints) found = found || d.joint == j;
            if (!found)
                r.Fail("primitives", "the rest of " + std::string(body::kPartNames[part]) +
                                         " does not give joint " + body::kSmplJointNames[j]);
        }
    }
    for (int j = 0; j < body::kNumSmplJoints; ++j) {
        if (!have[j]) r.Fail("joint_limits", std::string("has no entry for ") + body::kSmplJointNames[j]);
    }

    if (doc.contains("compositions")) {
        const json& comps = doc.at("compositions");
        if (!comps.is_array()) r.Fail("compositions", "is not a list");
        for (size_t i = 0; i < comps.size(); ++i) {
            const std::string p = "compositions[" + std::to_string(i) + "]";
            const json& e = comps[i];
            Composition def;
            const std::string base = r.String(e, "id", p);
            def.part = r.String(e, "part", p);
            if (def.part != "both_arms" && def.part != "body")
                r.Fail(p + ".part", "is not both_arms or body");
            const bool mirror = e.value("mirror", false);
            if (mirror != (base.find("{side}") != std::string::npos))
                r.Fail(p + ".id", "a mirrored composition needs {side} in its id (and only then)");
            def.phrasing_templates = r.Strings(e, "phrasings", p, true);
            def.heldout_templates = r.Strings(e, "heldout_phrasings", p, false);
            CheckVerbs(r, inv, def.phrasing_templates, p + ".phrasings");
            CheckVerbs(r, inv, def.heldout_templates, p + ".heldout_phrasings");
            const json& parts = r.Field(e, "parts", p);
            std::vector<std::pair<int, std::string>> members;
            for (auto it = parts.begin(); it != parts.end(); ++it) {
                int part = -1;
                for (int k = 0; k < body::kNumParts; ++k) {
                    if (it.key() == body::kPartNames[k]) part = k;
                }
                if (part < 0) r.Fail(p + ".parts." + it.key(), "is not a part name");
                if (!it.value().is_string()) r.Fail(p + ".parts." + it.key(), "is not a primitive name");
                members.emplace_back(part, it.value().get<std::string>());
            }
            for (int variant = 0; variant < (mirror ? 2 : 1); ++variant) {
                Composition v = def;
                v.mirrored = variant == 1;
                v.side = mirror ? (v.mirrored ? Side::kRight : Side::kLeft) : Side::kNone;
                v.name = ExpandTemplate(base, v.side, "the");
                v.id = def.part + "." + v.name;
                v.phrasings = ExpandAll(v.phrasing_templates, v.side);
                v.heldout_phrasings = ExpandAll(v.heldout_templates, v.side);
                v.parts = inv.rest;
                for (const auto& [part, name] : members) {
                    const int target = v.mirrored ? MirrorPart(part) : part;
                    const int idx = inv.FindPrimitive(std::string(body::kPartNames[target]) + "." + name);
                    if (idx < 0)
                        r.Fail(p + ".parts." + body::kPartNames[part], "names no primitive of that part");
                    v.parts[target] = idx;
                }
                v.mirror = static_cast<int>(inv.compositions.size()) + (mirror ? (variant == 0 ? 1 : -1) : 0);
                if (inv.FindComposition(v.id) >= 0) r.Fail(p + ".id", "'" + v.id + "' is defined twice");
                inv.compositions.push_back(std::move(v));
                if (e.contains("couplings")) {
                    const json& cs = e.at("couplings");
                    for (size_t k = 0; k < cs.size(); ++k) {
                        const std::string cp = p + ".couplings[" + std::to_string(k) + "]";
                        Coupling c;
                        c.id = base + "_" + std::to_string(k);
                        c.trigger = inv.compositions.back().id;
                        c.joints = r.Joints(r.Field(cs[k], "joints", cp), cp + ".joints");
                        if (variant == 1) {
                            for (auto& d : c.joints) d = MirrorDistribution(d);
                        }
                        c.why = cs[k].value("why", "");
                        inv.couplings.push_back(std::move(c));
                    }
                }
            }
        }
    }

    if (doc.contains("couplings")) {
        const json& cs = doc.at("couplings");
        if (!cs.is_array()) r.Fail("couplings", "is not a list");
        for (size_t i = 0; i < cs.size(); ++i) {
            const std::string p = "couplings[" + std::to_string(i) + "]";
            Coupling c;
            c.id = r.String(cs[i], "id", p);
            c.trigger = r.String(cs[i], "when", p);
            c.once = cs[i].value("once", false);
            c.why = cs[i].value("why", "");
            c.joints = r.Joints(r.Field(cs[i], "joints", p), p + ".joints");
            const int trig = inv.FindPrimitive(c.trigger);
            if (trig < 0 && inv.FindComposition(c.trigger) < 0)
                r.Fail(p + ".when", "'" + c.trigger + "' names no primitive or composition");
            inv.couplings.push_back(c);
            if (trig >= 0 && inv.primitives[trig].mirror != trig) {
                Coupling m = c;
                m.trigger = inv.primitives[inv.primitives[trig].mirror].id;
                for (auto& d : m.joints) d = MirrorDistribution(d);
                inv.couplings.push_back(std::move(m));
            }
        }
    }
    return inv;
}

std::string ResolveActionInventoryPath(const std::string& explicit_path) {
    return io::ResolveDataPath(explicit_path, {"action inventory", "GH_ACTIONS", "motion/actions.json", "",
                                               "pass --actions FILE or set GH_ACTIONS"});
}

ActionInventory LoadActionInventory(const std::string& path) {
    const std::string resolved = ResolveActionInventoryPath(path);
    return ParseActionInventory(io::ReadFileBytes(resolved), resolved);
}

}  // namespace gh::motion
