#include "io/image.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfOutputFile.h>
#include <ImfStdIO.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "io/error.h"
#include "io/file.h"

namespace gh::io {
namespace {

void CheckSize(const std::string& path, int width, int height) {
    if (width < 1 || height < 1 || width > 65536 || height > 65536) {
        throw Error(path + ": cannot write a " + std::to_string(width) + "×" + std::to_string(height) +
                    " image");
    }
}

}  // namespace

unsigned char EncodeByte(float value, Transfer transfer) {
    if (!(value > 0)) return 0;  // also NaN
    if (value >= 1) return 255;
    double v = value;
    if (transfer == Transfer::kSrgb) v = v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
    return static_cast<unsigned char>(std::lround(std::min(1.0, std::max(0.0, v)) * 255.0));
}

void WritePng8(const std::string& path, int width, int height, int channels, const float* data,
               Transfer transfer) {
    CheckSize(path, width, height);
    if (channels != 1 && channels != 3 && channels != 4) {
        throw Error(path + ": PNG needs 1, 3 or 4 channels, got " + std::to_string(channels));
    }
    cv::Mat img(height, width, CV_8UC(channels));
    for (int y = 0; y < height; ++y) {
        unsigned char* row = img.ptr<unsigned char>(y);
        const float* src = data + static_cast<size_t>(y) * width * channels;
        for (int x = 0; x < width; ++x) {
            const float* p = src + static_cast<size_t>(x) * channels;
            unsigned char* q = row + static_cast<size_t>(x) * channels;
            if (channels == 1) {
                q[0] = EncodeByte(p[0], transfer);
            } else {  // OpenCV stores BGR(A)
                q[0] = EncodeByte(p[2], transfer);
                q[1] = EncodeByte(p[1], transfer);
                q[2] = EncodeByte(p[0], transfer);
                if (channels == 4) q[3] = EncodeByte(p[3], Transfer::kLinear);
            }
        }
    }
    std::vector<unsigned char> bytes;
    bool ok = false;
    try {
        ok = cv::imencode(".png", img, bytes);
    } catch (const cv::Exception& e) {
        throw Error(path + ": PNG encoding failed: " + e.err);
    }
    if (!ok) throw Error(path + ": PNG encoding failed");
    WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

void WriteExr(const std::string& path, int width, int height, const std::vector<ExrChannel>& channels) {
    CheckSize(path, width, height);
    if (channels.empty()) throw Error(path + ": an EXR needs at least one channel");
    std::string bytes;
    try {
        Imf::Header header(width, height);
        header.compression() = Imf::ZIP_COMPRESSION;
        Imf::FrameBuffer fb;
        for (const ExrChannel& c : channels) {
            if (c.name.empty() || !c.data || c.stride < 1)
                throw Error(path + ": bad EXR channel '" + c.name + "'");
            header.channels().insert(c.name, Imf::Channel(Imf::FLOAT));
            // The slice's base pointer is only dereferenced inside the data window.
            fb.insert(c.name, Imf::Slice(Imf::FLOAT, const_cast<char*>(reinterpret_cast<const char*>(c.data)),
                                         sizeof(float) * c.stride, sizeof(float) * c.stride * size_t(width)));
        }
        Imf::StdOSStream stream;
        {
            Imf::OutputFile file(stream, header);
            file.setFrameBuffer(fb);
            file.writePixels(height);
        }
        bytes = stream.str();
    } catch (const Error&) {
        throw;
    } catch (const std::exception& e) {
        throw Error(path + ": EXR encoding failed: " + e.what());
    }
    WriteFileAtomic(path, bytes);
}

const std::vector<float>* ExrImage::Find(const std::string& name) const {
    for (size_t i = 0; i < names.size(); ++i) {
        if (names[i] == name) return &channels[i];
    }
    return nullptr;
}

ExrImage ReadExr(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "", "cannot open: no such file");
    ExrImage img;
    try {
        Imf::InputFile file(path.c_str());
        const Imath::Box2i dw = file.header().dataWindow();
        img.width = dw.max.x - dw.min.x + 1;
        img.height = dw.max.y - dw.min.y + 1;
        const size_t n = static_cast<size_t>(img.width) * img.height;
        for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it) {
            img.names.push_back(it.name());
        }
        img.channels.assign(img.names.size(), std::vector<float>(n));
        Imf::FrameBuffer fb;
        for (size_t i = 0; i < img.names.size(); ++i) {
            // Base pointer shifted so that (dw.min.x, dw.min.y) lands on element 0.
            char* base = reinterpret_cast<char*>(img.channels[i].data()) -
                         (static_cast<ptrdiff_t>(dw.min.x) + static_cast<ptrdiff_t>(dw.min.y) * img.width) *
                             static_cast<ptrdiff_t>(sizeof(float));
            fb.insert(img.names[i],
                      Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * size_t(img.width)));
        }
        file.setFrameBuffer(fb);
        file.readPixels(dw.min.y, dw.max.y);
    } catch (const std::exception& e) {
        throw InputError(path, "", std::string("cannot read EXR: ") + e.what());
    }
    return img;
}

RgbImage ReadRgbImage(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    RgbImage out;
    if (ext == ".exr") {
        const ExrImage exr = ReadExr(path);
        out.width = exr.width;
        out.height = exr.height;
        out.rgb.resize(size_t(exr.width) * exr.height * 3);
        const char* names[3] = {"R", "G", "B"};
        for (int c = 0; c < 3; ++c) {
            const std::vector<float>* ch = exr.Find(names[c]);
            if (!ch) throw InputError(path, std::string("channel '") + names[c] + "'", "is missing");
            for (size_t i = 0; i < ch->size(); ++i) out.rgb[3 * i + c] = (*ch)[i];
        }
        return out;
    }
    const std::string bytes = ReadFileBytes(path);
    cv::Mat img;
    try {
        img =
            cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<char*>(bytes.data())),
                         cv::IMREAD_ANYDEPTH | cv::IMREAD_COLOR);
    } catch (const cv::Exception& e) {
        throw InputError(path, "", "cannot decode the image: " + e.err);
    }
    if (img.empty())
        throw InputError(path, "", "cannot decode the image (not a PNG/JPEG/… file, or truncated)");
    const double max_code = img.depth() == CV_16U ? 65535.0 : 255.0;
    out.width = img.cols;
    out.height = img.rows;
    out.rgb.resize(size_t(img.cols) * img.rows * 3);
    for (int y = 0; y < img.rows; ++y) {
        for (int x = 0; x < img.cols; ++x) {
            float* q = &out.rgb[(size_t(y) * img.cols + x) * 3];
            for (int c = 0; c < 3; ++c) {
                const double v =
                    img.depth() == CV_16U ? img.at<cv::Vec3w>(y, x)[2 - c] : img.at<cv::Vec3b>(y, x)[2 - c];
                q[c] = static_cast<float>(v / max_code);  // OpenCV is BGR
            }
        }
    }
    return out;
}

struct Mp4Writer::Impl {
    std::string path;
    std::unique_ptr<TempFile> file;
    int width = 0, height = 0;
    cv::VideoWriter writer;
    cv::Mat frame;
    bool committed = false;
};

Mp4Writer::Mp4Writer(std::string path, int width, int height, double fps) : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    m.path = std::move(path);
    m.width = width;
    m.height = height;
    CheckSize(m.path, width, height);
    if (!(fps > 0) || !std::isfinite(fps)) throw Error(m.path + ": frame rate must be positive");
    // The backend picks the container from the extension, so the temporary name ends in .mp4 too.
    m.file = std::make_unique<TempFile>(m.path, ".mp4");
    // H.264 ('avc1', libx264 behind OpenCV's FFmpeg backend) is what browsers and players expect; it needs
    // even sizes (4:2:0). Odd sizes, or an FFmpeg without the encoder, fall back to MPEG-4 Part 2 ('mp4v').
    std::string why;
    try {
        const bool even = width % 2 == 0 && height % 2 == 0;
        if (!(even &&
              m.writer.open(m.file->temp_path(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'),
                            fps, cv::Size(width, height), true)) &&
            !m.writer.open(m.file->temp_path(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'),
                           fps, cv::Size(width, height), true)) {
            why = "OpenCV's FFmpeg backend has neither 'avc1' nor 'mp4v'";
        }
    } catch (const cv::Exception& e) {
        why = e.err;
    }
    if (!why.empty()) throw Error(m.path + ": cannot open an MP4 encoder: " + why);
    m.frame.create(height, width, CV_8UC3);
}

Mp4Writer::~Mp4Writer() {
    if (!impl_->committed) impl_->writer.release();  // before TempFile removes the file
}

void Mp4Writer::Add(const float* rgb, Transfer transfer) {
    Impl& m = *impl_;
    if (m.committed) throw Error(m.path + ": frame added after commit");
    for (int y = 0; y < m.height; ++y) {
        unsigned char* row = m.frame.ptr<unsigned char>(y);
        const float* src = rgb + static_cast<size_t>(y) * m.width * 3;
        for (int x = 0; x < m.width; ++x) {
            row[3 * x + 0] = EncodeByte(src[3 * x + 2], transfer);
            row[3 * x + 1] = EncodeByte(src[3 * x + 1], transfer);
            row[3 * x + 2] = EncodeByte(src[3 * x + 0], transfer);
        }
    }
    m.writer.write(m.frame);
}

void Mp4Writer::Commit() {
    Impl& m = *impl_;
    if (m.committed) return;
    m.writer.release();
    m.committed = true;
    std::error_code ec;
    auto size = std::filesystem::file_size(m.file->temp_path(), ec);
    if (ec || size == 0) throw Error(m.path + ": the MP4 encoder wrote nothing");
    m.file->Commit();
}

}  // namespace gh::io
