// Schedules: diffusion timestep ranges owned by the renderer side (the model server stays stateless) and
// learning-rate decay.
#pragma once

#include <cstdint>
#include <string>

namespace gh::optim {

// A value that moves with the iteration: constant, linear between two steps (threestudio's
// [start_step, start_value, end_value, end_step]: start_value until start_step, end_value from end_step), or
// "sqrt" annealing from start_value to end_value over [start_step, end_step] (value − (start −
// end)·√progress).
struct Schedule {
    enum class Kind { kConstant, kLinear, kSqrt };
    Kind kind = Kind::kConstant;
    int64_t start_step = 0, end_step = 1;
    double start = 0, end = 0;

    static Schedule Constant(double value);
    static Schedule Linear(int64_t start_step, double start, double end, int64_t end_step);
    static Schedule Sqrt(int64_t start_step, double start, double end, int64_t end_step);
    // "0.98", "linear:500:0.98:0.5:1000" or "sqrt:0:0.98:0.5:4000"; throws UsageError naming `what`.
    static Schedule Parse(const std::string& text, const std::string& what);

    double At(int64_t step) const;
};

// Exponential decay from `initial` to `final` over `steps` (3DGS's position learning rate), log-linear.
double ExponentialDecay(double initial, double final_value, int64_t step, int64_t steps);

}  // namespace gh::optim
