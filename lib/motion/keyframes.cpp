#include <algorithm>
#include <cmath>
#include <set>

#include "motion/readers.h"

namespace gh::motion {

std::vector<int> SelectKeyframes(const std::vector<std::array<float, 72>>& poses, int begin, int end,
                                 double fps, const KeyframeOptions& o) {
    begin = std::max(begin, 0);
    end = std::min<int>(end, static_cast<int>(poses.size()));
    std::set<int> picked;
    if (end <= begin) return {};
    if (o.mode == "interval" || o.mode == "both") {
        const int step = std::max(1, static_cast<int>(std::lround(o.interval_s * fps)));
        for (int f = begin; f < end && int(picked.size()) < o.max; f += step) picked.insert(f);
    }
    if (o.mode == "peaks" || o.mode == "both") {
        // Displacement of the body pose (joints 1–21; the global orient is where the body faces, not its
        // pose) from the clip's mean pose; the frames where it peaks are the extremes of the motion cycle.
        const int n = end - begin;
        std::array<double, 63> mean{};
        for (int f = begin; f < end; ++f)
            for (int k = 0; k < 63; ++k) mean[k] += poses[f][3 + k];
        for (double& m : mean) m /= n;
        std::vector<double> d(n);
        for (int f = 0; f < n; ++f) {
            double s = 0;
            for (int k = 0; k < 63; ++k)
                s += (poses[begin + f][3 + k] - mean[k]) * (poses[begin + f][3 + k] - mean[k]);
            d[f] = std::sqrt(s);
        }
        const int w = std::max(1, static_cast<int>(std::lround(o.window_s * fps)));
        std::vector<std::pair<double, int>> peaks;
        for (int f = 0; f < n; ++f) {
            bool peak = true;
            for (int g = std::max(0, f - w); g <= std::min(n - 1, f + w) && peak; ++g) {
                // Ties go to the earliest frame, so a plateau yields one peak.
                if (d[g] > d[f] || (d[g] == d[f] && g < f)) peak = false;
            }
            if (peak) peaks.push_back({d[f], begin + f});
        }
        std::stable_sort(peaks.begin(), peaks.end(),
                         [](const auto& a, const auto& b) { return a.first > b.first; });
        const int limit = o.mode == "both" ? o.max * 2 : o.max;
        for (const auto& p : peaks) {
            if (int(picked.size()) >= limit) break;
            picked.insert(p.second);
        }
    }
    return {picked.begin(), picked.end()};
}

}  // namespace gh::motion
