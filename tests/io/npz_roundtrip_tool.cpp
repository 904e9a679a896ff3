// Test helper for check_npz_numpy.py: rewrites an .npz with our writer so numpy can judge the result.
//   npz_roundtrip_tool IN OUT deflate|store   read IN, write OUT (deflated or stored members)
//   npz_roundtrip_tool --many N OUT           write N int32 scalars "k<i>" = i (N >= 65535 needs ZIP64)
#include <cstdint>
#include <iostream>
#include <string>

#include "io/error.h"
#include "io/npz.h"

int main(int argc, char** argv) {
    const std::string mode = argc == 4 ? argv[3] : "";
    const bool many = argc == 4 && std::string(argv[1]) == "--many";
    if (!many && mode != "deflate" && mode != "store") {
        std::cerr << "usage: npz_roundtrip_tool IN OUT deflate|store | --many N OUT\n";
        return 2;
    }
    try {
        if (many) {
            gh::io::Npz npz;
            const int n = std::stoi(argv[2]);
            for (int i = 0; i < n; ++i) {
                npz.Set("k" + std::to_string(i), gh::io::Array::From<int32_t>({}, {i}));
            }
            gh::io::WriteNpz(argv[3], npz, /*compress=*/false);
        } else {
            gh::io::WriteNpz(argv[2], gh::io::ReadNpz(argv[1]), mode == "deflate");
        }
    } catch (const gh::Error& e) {
        std::cerr << "npz_roundtrip_tool: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
