// A screenshot of a GLFW window as the X server shows it (XGetImage), for `gsview --screenshot`: it checks
// the whole path to the screen, not only the GL framebuffer (whose front buffer llvmpipe leaves undefined
// after a swap).
#pragma once

#include <cstdint>
#include <vector>

struct GLFWwindow;

namespace gh::view {

// The window's top-left width × height pixels as RGB8, top row first; false when GLFW does not run on X11
// or the image cannot be read.
bool CaptureX11Window(GLFWwindow* window, int width, int height, std::vector<uint8_t>* rgb);

}  // namespace gh::view
