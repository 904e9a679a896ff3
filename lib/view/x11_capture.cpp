#include "view/x11_capture.h"

#include <algorithm>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <X11/Xlib.h>
#include <X11/Xutil.h>

// GLFW's X11 native access (glfw3native.h, which would also need the Xrandr headers): exported by libglfw's
// X11 build.
extern "C" Display* glfwGetX11Display(void);
extern "C" ::Window glfwGetX11Window(GLFWwindow* window);

namespace gh::view {
namespace {

int Shift(unsigned long mask) {
    int s = 0;
    while (mask != 0 && (mask & 1) == 0) mask >>= 1, ++s;
    return s;
}

}  // namespace

bool CaptureX11Window(GLFWwindow* window, int width, int height, std::vector<uint8_t>* rgb) {
    Display* display = glfwGetX11Display();
    const ::Window xwindow = glfwGetX11Window(window);
    if (display == nullptr || xwindow == 0) return false;
    XSync(display, False);
    XImage* img = XGetImage(display, xwindow, 0, 0, static_cast<unsigned>(width),
                            static_cast<unsigned>(height), AllPlanes, ZPixmap);
    if (img == nullptr) return false;
    const unsigned long masks[3] = {img->red_mask, img->green_mask, img->blue_mask};
    int shifts[3], maxes[3];
    for (int c = 0; c < 3; ++c) {
        shifts[c] = Shift(masks[c]);
        maxes[c] = static_cast<int>(masks[c] >> shifts[c]);
    }
    rgb->resize(static_cast<size_t>(width) * height * 3);
    for (int y = 0; y < height; ++y) {
        for (int x = 0; x < width; ++x) {
            const unsigned long p = XGetPixel(img, x, y);
            for (int c = 0; c < 3; ++c) {
                const int v = static_cast<int>((p & masks[c]) >> shifts[c]);
                (*rgb)[(static_cast<size_t>(y) * width + x) * 3 + c] = static_cast<uint8_t>(
                    maxes[c] == 255 ? v : (v * 255 + maxes[c] / 2) / std::max(maxes[c], 1));
            }
        }
    }
    XDestroyImage(img);
    return true;
}

}  // namespace gh::view
