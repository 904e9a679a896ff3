#include "view/osmesa_context.h"

#include <GL/osmesa.h>
#include <dlfcn.h>

#include <string>

#include "io/error.h"

namespace gh::view {

struct OsmesaContext::Impl {
    void* lib = nullptr;
    OSMesaContext ctx = nullptr;
    std::vector<uint8_t> buffer;  // the colour buffer OSMesa renders into
    decltype(&::OSMesaDestroyContext) destroy = nullptr;

    ~Impl() {
        if (ctx != nullptr && destroy != nullptr) destroy(ctx);
        if (lib != nullptr) dlclose(lib);
    }
};

OsmesaContext::OsmesaContext(int width, int height)
    : impl_(std::make_unique<Impl>()), width_(width), height_(height) {
    std::string tried;
    for (const char* name : {"libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so"}) {
        // RTLD_LOCAL: OSMesa's gl* stay out of the global symbol namespace.
        impl_->lib = dlopen(name, RTLD_NOW | RTLD_LOCAL);
        if (impl_->lib != nullptr) break;
        tried += std::string(tried.empty() ? "" : ", ") + name;
    }
    if (impl_->lib == nullptr) {
        throw Error("cannot load OSMesa for --headless (tried " + tried + "): install libosmesa6");
    }
    auto sym = [&](const char* s) {
        void* p = dlsym(impl_->lib, s);
        if (p == nullptr) throw Error(std::string("libOSMesa has no ") + s);
        return p;
    };
    auto create_ext = reinterpret_cast<decltype(&::OSMesaCreateContextExt)>(sym("OSMesaCreateContextExt"));
    auto make_current = reinterpret_cast<decltype(&::OSMesaMakeCurrent)>(sym("OSMesaMakeCurrent"));
    auto get_proc = reinterpret_cast<decltype(&::OSMesaGetProcAddress)>(sym("OSMesaGetProcAddress"));
    impl_->destroy = reinterpret_cast<decltype(&::OSMesaDestroyContext)>(sym("OSMesaDestroyContext"));

    impl_->ctx = create_ext(OSMESA_RGBA, 24, 0, 0, nullptr);
    if (impl_->ctx == nullptr) throw Error("OSMesa could not create an OpenGL context");
    impl_->buffer.resize(static_cast<size_t>(width) * height * 4);
    if (!make_current(impl_->ctx, impl_->buffer.data(), GL_UNSIGNED_BYTE, width, height)) {
        throw Error("OSMesa could not make a " + std::to_string(width) + "x" + std::to_string(height) +
                    " context current");
    }
    void* lib = impl_->lib;
    gl_.Load(
        [&](const char* name) -> void* {
            void* p = reinterpret_cast<void*>(get_proc(name));
            return p != nullptr ? p : dlsym(lib, name);
        },
        "OSMesa");
}

OsmesaContext::~OsmesaContext() = default;

}  // namespace gh::view
