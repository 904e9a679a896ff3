// motiongen_corpus_grid — the picture in docs/data.md: corpus samples posed as surface Gaussians (smpl2gs),
// rendered from the front-left by gsrender's library call, captioned with their sentences and tiled with
// OpenCV.
//   motiongen_corpus_grid CORPUS.npz OUT.jpg INDEX...
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "body/smpl2gs.h"
#include "io/npz.h"
#include "splat/gsrender.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) {
    if (argc < 4) {
        std::cerr << "usage: motiongen_corpus_grid CORPUS.npz OUT.jpg INDEX...\n";
        return 2;
    }
    try {
        const gh::io::Npz corpus = gh::io::ReadNpz(argv[1]);
        const auto poses = corpus.GetFloats("poses"), betas = corpus.GetFloats("betas");
        const auto texts = corpus.Get("text").Strings();
        const fs::path tmp = fs::temp_directory_path() / "motiongen_corpus_grid";
        fs::create_directories(tmp);
        const int tile = 240, caption = 58, cols = 4;
        std::vector<cv::Mat> tiles;
        for (int a = 3; a < argc; ++a) {
            const int i = std::stoi(argv[a]);
            gh::io::Npz pose;
            pose.Set("poses",
                     gh::io::Array::From<float>(
                         {1, 72}, std::vector<float>(poses.begin() + 72 * i, poses.begin() + 72 * i + 72)));
            pose.Set("betas",
                     gh::io::Array::From<float>(
                         {1, 10}, std::vector<float>(betas.begin() + 10 * i, betas.begin() + 10 * i + 10)));
            gh::io::WriteNpz((tmp / "pose.npz").string(), pose);
            gh::body::Smpl2gsOptions s;
            s.pose_path = (tmp / "pose.npz").string();
            s.output = (tmp / "human.ply").string();
            s.gaussians.mode = gh::body::GaussianMode::kSurface;
            s.gaussians.count = 60000;
            s.gaussians.color = gh::body::ColorScheme::kParts;
            s.gaussians.opacity = 0.6;
            gh::body::RunSmpl2gs(s);
            gh::splat::GsrenderOptions r;
            r.input = s.output;
            r.output_dir = (tmp / ("view" + std::to_string(a))).string();
            r.orbit = 8;  // view 1 = 45° toward the body's left
            r.elevation = 10;
            r.radius = 3.6;
            r.width = r.height = tile;
            r.background = Eigen::Vector3d(1, 1, 1);
            r.write_exr = false;
            gh::splat::RunGsrender(r);
            cv::Mat img = cv::imread(r.output_dir + "/0001.png");
            cv::Mat cell(tile + caption, tile, CV_8UC3, cv::Scalar(255, 255, 255));
            img.copyTo(cell(cv::Rect(0, 0, tile, tile)));
            // Word-wrap the sentence into the caption strip.
            std::istringstream words(texts[i]);
            std::string line, word;
            int y = tile + 14;
            auto flush = [&] {
                cv::putText(cell, line, {4, y}, cv::FONT_HERSHEY_SIMPLEX, 0.36, cv::Scalar(30, 30, 30), 1,
                            cv::LINE_AA);
                y += 14;
                line.clear();
            };
            while (words >> word) {
                const std::string next = line.empty() ? word : line + " " + word;
                int base = 0;
                if (cv::getTextSize(next, cv::FONT_HERSHEY_SIMPLEX, 0.36, 1, &base).width > tile - 8) flush();
                line = line.empty() ? word : line + " " + word;
            }
            if (!line.empty()) flush();
            tiles.push_back(cell);
        }
        while (tiles.size() % cols)
            tiles.push_back(cv::Mat(tile + caption, tile, CV_8UC3, cv::Scalar(255, 255, 255)));
        std::vector<cv::Mat> rows;
        for (size_t k = 0; k < tiles.size(); k += cols) {
            cv::Mat row;
            cv::hconcat(std::vector<cv::Mat>(tiles.begin() + k, tiles.begin() + k + cols), row);
            rows.push_back(row);
        }
        cv::Mat grid;
        cv::vconcat(rows, grid);
        cv::imwrite(argv[2], grid, {cv::IMWRITE_JPEG_QUALITY, 85, cv::IMWRITE_PNG_COMPRESSION, 9});
        fs::remove_all(tmp);
    } catch (const std::exception& e) {
        std::cerr << "motiongen_corpus_grid: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
