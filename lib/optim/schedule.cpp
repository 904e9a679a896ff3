#include "optim/schedule.h"

#include <cmath>
#include <sstream>
#include <vector>

#include "io/error.h"

namespace gh::optim {

Schedule Schedule::Constant(double value) {
    Schedule s;
    s.start = s.end = value;
    return s;
}

Schedule Schedule::Linear(int64_t start_step, double start, double end, int64_t end_step) {
    Schedule s;
    s.kind = Kind::kLinear;
    s.start_step = start_step;
    s.end_step = end_step;
    s.start = start;
    s.end = end;
    return s;
}

Schedule Schedule::Sqrt(int64_t start_step, double start, double end, int64_t end_step) {
    Schedule s = Linear(start_step, start, end, end_step);
    s.kind = Kind::kSqrt;
    return s;
}

Schedule Schedule::Parse(const std::string& text, const std::string& what) {
    auto bad = [&](const std::string& why) {
        return UsageError(what + ": '" + text + "' " + why +
                          " (expected VALUE, linear:START_STEP:START:END:END_STEP or sqrt:…)");
    };
    std::vector<std::string> parts;
    std::stringstream ss(text);
    for (std::string p; std::getline(ss, p, ':');) parts.push_back(p);
    auto number = [&](const std::string& s) {
        size_t used = 0;
        double v = 0;
        try {
            v = std::stod(s, &used);
        } catch (const std::exception&) {
            used = 0;
        }
        if (used == 0 || used != s.size() || !std::isfinite(v)) throw bad("has a bad number '" + s + "'");
        return v;
    };
    if (parts.size() == 1) return Constant(number(parts[0]));
    if (parts.size() != 5 || (parts[0] != "linear" && parts[0] != "sqrt")) throw bad("is not a schedule");
    const double s0 = number(parts[1]), s1 = number(parts[4]);
    if (s0 != std::floor(s0) || s1 != std::floor(s1) || s0 < 0 || s1 <= s0) {
        throw bad("needs whole steps with START_STEP < END_STEP");
    }
    const auto a = static_cast<int64_t>(s0), b = static_cast<int64_t>(s1);
    return parts[0] == "linear" ? Linear(a, number(parts[2]), number(parts[3]), b)
                                : Sqrt(a, number(parts[2]), number(parts[3]), b);
}

double Schedule::At(int64_t step) const {
    if (kind == Kind::kConstant || step <= start_step) return start;
    if (step >= end_step) return end;
    const double progress =
        static_cast<double>(step - start_step) / static_cast<double>(end_step - start_step);
    const double f = kind == Kind::kLinear ? progress : std::sqrt(progress);
    return start + (end - start) * f;
}

double ExponentialDecay(double initial, double final_value, int64_t step, int64_t steps) {
    if (steps <= 0 || step >= steps) return final_value;
    if (step <= 0) return initial;
    const double t = static_cast<double>(step) / static_cast<double>(steps);
    return std::exp(std::log(initial) * (1 - t) + std::log(final_value) * t);
}

}  // namespace gh::optim
