// Image and video output: 8-bit PNG, float32 OpenEXR, MP4. Pixels are row-major, top row first, channels
// interleaved. Every write is atomic (a temporary file in the target folder, renamed at the end) and throws
// gh::Error naming the path.
#pragma once

#include <memory>
#include <string>
#include <vector>

namespace gh::io {

// How float values become 8-bit codes: round(255 · clamp(f(v), 0, 1)), NaN → 0.
enum class Transfer {
    kSrgb,    // f = the sRGB OETF (IEC 61966-2-1): for linear-light values; linear 0.5 → 188
    kLinear,  // f = identity: values already display-encoded (the INRIA 3DGS convention), alpha, masks
};

// Writes a PNG with 1 (gray), 3 (RGB) or 4 (RGBA) channels from floats in [0, 1]. `transfer` applies to the
// colour channels; the alpha channel of an RGBA image is always written linearly.
void WritePng8(const std::string& path, int width, int height, int channels, const float* data,
               Transfer transfer = Transfer::kSrgb);

// One named float32 EXR channel ("R", "G", "B", "A", "Z", …), H×W row-major, `stride` floats between
// consecutive pixels (3 to pick one channel out of interleaved RGB).
struct ExrChannel {
    std::string name;
    const float* data = nullptr;
    int stride = 1;
};

// Writes a scanline OpenEXR with FLOAT (32-bit) channels, ZIP-compressed (lossless).
void WriteExr(const std::string& path, int width, int height, const std::vector<ExrChannel>& channels);

struct ExrImage {
    int width = 0, height = 0;
    std::vector<std::string> names;            // as stored (OpenEXR sorts them by name)
    std::vector<std::vector<float>> channels;  // each H×W, converted to float
    // The channel with this name, or nullptr.
    const std::vector<float>* Find(const std::string& name) const;
};

// Reads every channel of an EXR file (any pixel type) as float. Throws InputError naming the path.
ExrImage ReadExr(const std::string& path);

// An RGB image as floats, H×W×3.
struct RgbImage {
    int width = 0, height = 0;
    std::vector<float> rgb;
};

// Reads an RGB image: OpenEXR by extension (channels R, G, B as stored), otherwise any format OpenCV decodes
// (PNG, JPEG, …; 8- or 16-bit, gray or with alpha) as codes / max code, no transfer curve (3DGS colours are
// display-encoded, as gsrender writes them). Throws InputError naming the path (and the missing channel).
RgbImage ReadRgbImage(const std::string& path);

// Streams 8-bit RGB frames into an MP4 (OpenCV's FFmpeg backend: H.264 'avc1' at even sizes, else or without
// libx264 MPEG-4 Part 2 'mp4v'). The frames go to a temporary
// file in the target folder; Commit() renames it into place, and destroying the writer uncommitted removes
// it.
class Mp4Writer {
  public:
    // Throws Error if the folder is not writable or no MP4 encoder is available.
    Mp4Writer(std::string path, int width, int height, double fps);
    ~Mp4Writer();
    Mp4Writer(const Mp4Writer&) = delete;
    Mp4Writer& operator=(const Mp4Writer&) = delete;

    // Adds one H×W×3 frame of floats in [0, 1], converted with `transfer`.
    void Add(const float* rgb, Transfer transfer = Transfer::kSrgb);
    void Commit();

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// The 8-bit code for one value (exposed for tests and for callers that build their own buffers).
unsigned char EncodeByte(float value, Transfer transfer);

}  // namespace gh::io
