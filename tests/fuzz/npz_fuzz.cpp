// libFuzzer harness for the NPZ reader: any bytes must parse or throw gh::Error, never crash, hang or
// allocate wildly; whatever parses must serialise and parse back to the same arrays.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "io/error.h"
#include "io/npz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    gh::io::Npz npz;
    try {
        npz = gh::io::ParseNpz(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.npz");
    } catch (const gh::Error&) {
        return 0;
    }
    for (bool compress : {false, true}) {
        const gh::io::Npz back = gh::io::ParseNpz(gh::io::SerializeNpz(npz, compress), "again.npz");
        if (back.keys() != npz.keys()) std::abort();
        for (const auto& key : npz.keys()) {
            const gh::io::Array& a = npz.Get(key);
            const gh::io::Array& b = back.Get(key);
            if (a.dtype != b.dtype || a.shape != b.shape || a.str_len != b.str_len || a.data != b.data) {
                std::abort();
            }
        }
    }
    return 0;
}
