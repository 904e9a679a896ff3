// PNG / EXR / MP4 writers, read back with independent readers (OpenCV, OpenEXR).
#include "io/image.h"

#include <ImfChannelList.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

#include "io/error.h"

namespace gh::io {
namespace {

namespace fs = std::filesystem;

class ImageTest : public ::testing::Test {
  protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() / ("image_test_" + std::to_string(::getpid()) + "_" +
                                            ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::create_directories(dir_);
    }
    void TearDown() override { fs::remove_all(dir_); }
    std::string Path(const std::string& name) const { return (dir_ / name).string(); }
    // Only the named files, no temporaries left behind.
    std::vector<std::string> Files() const {
        std::vector<std::string> names;
        for (auto& e : fs::directory_iterator(dir_)) names.push_back(e.path().filename().string());
        std::sort(names.begin(), names.end());
        return names;
    }
    fs::path dir_;
};

TEST(EncodeByte, SrgbAndLinearKnownValues) {
    EXPECT_EQ(EncodeByte(0.5f, Transfer::kSrgb), 188);
    EXPECT_EQ(EncodeByte(0.5f, Transfer::kLinear), 128);
    EXPECT_EQ(EncodeByte(0.0f, Transfer::kSrgb), 0);
    EXPECT_EQ(EncodeByte(1.0f, Transfer::kSrgb), 255);
    EXPECT_EQ(EncodeByte(0.18f, Transfer::kSrgb), 118);    // mid grey
    EXPECT_EQ(EncodeByte(0.002f, Transfer::kSrgb), 7);     // linear toe: 12.92 · 0.002 · 255 = 6.6
    EXPECT_EQ(EncodeByte(0.2159f, Transfer::kSrgb), 128);  // the inverse OETF of 128/255
    EXPECT_EQ(EncodeByte(-3.0f, Transfer::kSrgb), 0);
    EXPECT_EQ(EncodeByte(7.0f, Transfer::kLinear), 255);
    EXPECT_EQ(EncodeByte(NAN, Transfer::kSrgb), 0);
    EXPECT_EQ(EncodeByte(INFINITY, Transfer::kSrgb), 255);
    // Monotone.
    int last = 0;
    for (int i = 0; i <= 1000; ++i) {
        int b = EncodeByte(i / 1000.0f, Transfer::kSrgb);
        EXPECT_GE(b, last);
        last = b;
    }
}

TEST_F(ImageTest, PngRgbIsSrgbEncodedInRgbOrder) {
    const int w = 3, h = 2;
    std::vector<float> rgb = {
        0.5f,  0,     1,     1, 0,  0,   0,      1,    0,  // top row: (0.5,0,1), red, green
        0.18f, 0.18f, 0.18f, 2, -1, NAN, 0.002f, 0.5f, 0.999f};
    WritePng8(Path("a.png"), w, h, 3, rgb.data());
    cv::Mat img = cv::imread(Path("a.png"), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(img.type(), CV_8UC3);
    ASSERT_EQ(img.cols, w);
    ASSERT_EQ(img.rows, h);
    auto px = [&](int x, int y) { return img.at<cv::Vec3b>(y, x); };  // BGR
    EXPECT_EQ(px(0, 0), cv::Vec3b(255, 0, 188));
    EXPECT_EQ(px(1, 0), cv::Vec3b(0, 0, 255));
    EXPECT_EQ(px(2, 0), cv::Vec3b(0, 255, 0));
    EXPECT_EQ(px(0, 1), cv::Vec3b(118, 118, 118));
    EXPECT_EQ(px(1, 1), cv::Vec3b(0, 0, 255));
    EXPECT_EQ(px(2, 1), cv::Vec3b(255, 188, 7));
    EXPECT_EQ(Files(), std::vector<std::string>{"a.png"});
}

TEST_F(ImageTest, PngLinearGrayAndRgbaAlphaIsLinear) {
    std::vector<float> g = {0, 0.25f, 0.5f, 1};
    WritePng8(Path("g.png"), 2, 2, 1, g.data(), Transfer::kLinear);
    cv::Mat img = cv::imread(Path("g.png"), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(img.type(), CV_8UC1);
    EXPECT_EQ(img.at<uint8_t>(0, 0), 0);
    EXPECT_EQ(img.at<uint8_t>(0, 1), 64);
    EXPECT_EQ(img.at<uint8_t>(1, 0), 128);
    EXPECT_EQ(img.at<uint8_t>(1, 1), 255);

    std::vector<float> rgba = {0.5f, 0.5f, 0.5f, 0.5f};
    WritePng8(Path("a.png"), 1, 1, 4, rgba.data(), Transfer::kSrgb);
    img = cv::imread(Path("a.png"), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(img.type(), CV_8UC4);
    EXPECT_EQ(img.at<cv::Vec4b>(0, 0), cv::Vec4b(188, 188, 188, 128));
}

TEST_F(ImageTest, PngErrorsNameThePath) {
    std::vector<float> px(4, 0.f);
    EXPECT_THROW(WritePng8(Path("x.png"), 1, 1, 2, px.data()), Error);
    std::string bad = Path("missing/x.png");
    try {
        WritePng8(bad, 1, 1, 1, px.data());
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()).rfind(bad, 0), 0u) << e.what();
    }
    EXPECT_TRUE(Files().empty());
}

TEST_F(ImageTest, ExrIsFloat32AndExact) {
    const int w = 5, h = 3;
    std::vector<float> rgb(w * h * 3), z(w * h);
    for (int i = 0; i < w * h; ++i) {
        rgb[3 * i] = 0.1f * i;
        rgb[3 * i + 1] = -1.5f + i * 1e-3f;
        rgb[3 * i + 2] = 1e6f / (i + 1);  // beyond half's range
        z[i] = 3.14159274f + i;
    }
    WriteExr(Path("c.exr"), w, h, {{"R", rgb.data(), 3}, {"G", rgb.data() + 1, 3}, {"B", rgb.data() + 2, 3}});
    WriteExr(Path("d.exr"), w, h, {{"Z", z.data(), 1}});
    EXPECT_EQ(Files(), (std::vector<std::string>{"c.exr", "d.exr"}));

    // OpenEXR itself: channel types are FLOAT.
    Imf::InputFile file(Path("c.exr").c_str());
    int count = 0;
    for (auto it = file.header().channels().begin(); it != file.header().channels().end(); ++it, ++count) {
        EXPECT_EQ(it.channel().type, Imf::FLOAT) << it.name();
    }
    EXPECT_EQ(count, 3);
    EXPECT_EQ(file.header().dataWindow().max.x, w - 1);
    EXPECT_EQ(file.header().dataWindow().max.y, h - 1);

    ExrImage c = ReadExr(Path("c.exr"));
    ASSERT_EQ(c.width, w);
    ASSERT_EQ(c.height, h);
    ASSERT_NE(c.Find("R"), nullptr);
    ASSERT_NE(c.Find("G"), nullptr);
    ASSERT_NE(c.Find("B"), nullptr);
    EXPECT_EQ(c.Find("A"), nullptr);
    for (int i = 0; i < w * h; ++i) {
        EXPECT_EQ((*c.Find("R"))[i], rgb[3 * i]);
        EXPECT_EQ((*c.Find("G"))[i], rgb[3 * i + 1]);
        EXPECT_EQ((*c.Find("B"))[i], rgb[3 * i + 2]);
    }
    ExrImage d = ReadExr(Path("d.exr"));
    ASSERT_EQ(d.names, std::vector<std::string>{"Z"});
    EXPECT_EQ(d.channels[0], z);

    // OpenCV's independent reader agrees (BGR order, float).
    cv::Mat img = cv::imread(Path("c.exr"), cv::IMREAD_UNCHANGED);
    if (!img.empty()) {  // OpenCV 4.6 may be built with EXR reading disabled at run time
        ASSERT_EQ(img.type(), CV_32FC3);
        EXPECT_EQ(img.at<cv::Vec3f>(2, 4)[2], rgb[3 * 14]);
        EXPECT_EQ(img.at<cv::Vec3f>(2, 4)[0], rgb[3 * 14 + 2]);
    }
}

TEST_F(ImageTest, ExrErrors) {
    std::vector<float> z(4, 0.f);
    EXPECT_THROW(WriteExr(Path("x.exr"), 2, 2, {}), Error);
    EXPECT_THROW(WriteExr(Path("no/x.exr"), 2, 2, {{"Z", z.data(), 1}}), Error);
    EXPECT_TRUE(Files().empty());
    EXPECT_THROW(ReadExr(Path("none.exr")), InputError);
    WritePng8(Path("p.png"), 2, 2, 1, z.data());
    try {
        ReadExr(Path("p.png"));
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), Path("p.png"));
    }
}

TEST_F(ImageTest, Mp4WriterCommitsOrLeavesNothing) {
    const int w = 64, h = 48;
    std::vector<float> frame(w * h * 3, 0.25f);
    {
        Mp4Writer abandoned(Path("gone.mp4"), w, h, 10);
        abandoned.Add(frame.data());
    }
    EXPECT_TRUE(Files().empty());
    Mp4Writer video(Path("v.mp4"), w, h, 10);
    for (int i = 0; i < 5; ++i) {
        std::fill(frame.begin(), frame.end(), i / 5.0f);
        video.Add(frame.data());
    }
    video.Commit();
    EXPECT_EQ(Files(), std::vector<std::string>{"v.mp4"});
    EXPECT_GT(fs::file_size(Path("v.mp4")), 100u);
    // OpenCV decodes it back: 5 frames of the right size, brightness rising to the last frame, 0.8 linear.
    cv::VideoCapture in(Path("v.mp4"), cv::CAP_FFMPEG);
    ASSERT_TRUE(in.isOpened());
    cv::Mat f;
    int frames = 0;
    double last_mean = -1;
    while (in.read(f)) {
        ASSERT_EQ(f.cols, w);
        ASSERT_EQ(f.rows, h);
        double m = cv::mean(f)[0];
        EXPECT_GT(m, last_mean);
        last_mean = m;
        ++frames;
    }
    EXPECT_EQ(frames, 5);
    EXPECT_NEAR(last_mean, EncodeByte(0.8f, Transfer::kSrgb), 4);
    EXPECT_THROW(Mp4Writer(Path("no/v.mp4"), w, h, 10), Error);
}

// Even sizes are H.264 (what browsers play: the demo's index.html), odd sizes fall back to MPEG-4 Part 2.
TEST_F(ImageTest, Mp4WriterPicksH264AtEvenSizes) {
    const auto codec_of = [&](const std::string& name, int w, int h) {
        std::vector<float> frame(static_cast<size_t>(w) * h * 3, 0.5f);
        Mp4Writer video(Path(name), w, h, 10);
        for (int i = 0; i < 3; ++i) video.Add(frame.data());
        video.Commit();
        cv::VideoCapture in(Path(name), cv::CAP_FFMPEG);
        EXPECT_TRUE(in.isOpened());
        const int fourcc = static_cast<int>(in.get(cv::CAP_PROP_FOURCC));
        return std::string{static_cast<char>(fourcc & 255), static_cast<char>((fourcc >> 8) & 255),
                           static_cast<char>((fourcc >> 16) & 255), static_cast<char>((fourcc >> 24) & 255)};
    };
    EXPECT_EQ(codec_of("even.mp4", 64, 48), "avc1");
    EXPECT_EQ(codec_of("odd.mp4", 63, 47), "mp4v");
}

}  // namespace
}  // namespace gh::io
