// Test helper for check_gaussian_ply.py, which reads what we write with plyfile (an independent reader).
//
//   gaussian_ply_write_tool OUT.ply DEGREE      writes the synthetic cloud below, with binding extras
//   gaussian_ply_write_tool --roundtrip IN OUT  reads IN with our reader and writes it with our writer
//
// The synthetic cloud has N = 11 Gaussians; with V(n, j) = ((31 n + 17 j) mod 97) / 32 − 1.5 (exact in
// float):
//   x, y, z = V(n, 0..2);  sh[(n K + k) 3 + c] = V(n, 100 + 3k + c) (k = 0 is f_dc);  opacity = V(n, 20);
//   scale_c = V(n, 30 + c);  rot_i = V(n, 40 + i), plus 4 for rot_0 (written as is, not normalised);
//   part = n mod 6;  bind_face = 1000 n − 3;  bind_b0, bind_b1, bind_offset = V(n, 50), V(n, 51), V(n, 52).
#include <cstdio>
#include <cstdlib>
#include <string>

#include "io/error.h"
#include "io/gaussian_ply.h"

namespace {

constexpr int kCount = 11;

float V(int n, int j) { return static_cast<float>(((31 * n + 17 * j) % 97) / 32.0 - 1.5); }

gh::io::GaussianCloud Synthetic(int degree) {
    gh::io::GaussianCloud c;
    c.Resize(kCount, degree);
    const int K = c.num_sh();
    for (int n = 0; n < kCount; ++n) {
        for (int i = 0; i < 3; ++i) c.means[3 * n + i] = V(n, i);
        for (int k = 0; k < K; ++k) {
            for (int ch = 0; ch < 3; ++ch) c.sh[(n * K + k) * 3 + ch] = V(n, 100 + 3 * k + ch);
        }
        c.opacities[n] = V(n, 20);
        for (int i = 0; i < 3; ++i) c.log_scales[3 * n + i] = V(n, 30 + i);
        for (int i = 0; i < 4; ++i) c.quats[4 * n + i] = V(n, 40 + i) + (i == 0 ? 4.0f : 0.0f);
        c.binding.part.push_back(static_cast<uint8_t>(n % 6));
        c.binding.face.push_back(1000 * n - 3);
        c.binding.b0.push_back(V(n, 50));
        c.binding.b1.push_back(V(n, 51));
        c.binding.offset.push_back(V(n, 52));
    }
    c.comments = {"gaussian_ply_write_tool degree " + std::to_string(degree)};
    return c;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        if (argc == 4 && std::string(argv[1]) == "--roundtrip") {
            gh::io::WriteGaussianPly(argv[3], gh::io::ReadGaussianPly(argv[2]));
            return 0;
        }
        if (argc == 3) {
            const int degree = std::atoi(argv[2]);
            gh::io::WriteGaussianPly(argv[1], Synthetic(degree));
            return 0;
        }
        std::fprintf(stderr, "usage: gaussian_ply_write_tool OUT.ply DEGREE | --roundtrip IN OUT\n");
        return 2;
    } catch (const gh::Error& e) {
        std::fprintf(stderr, "gaussian_ply_write_tool: %s\n", e.what());
        return 1;
    }
}
