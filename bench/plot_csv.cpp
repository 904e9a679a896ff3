// plot_csv — a line chart PNG from a CSV through eval::EncodeLineChart, the chart evalfid and training use
// (scripts/reproduce.sh draws its figures with it).
//   plot_csv IN.csv OUT.png --x COL --y COL[,COL…] [--group COL] [--title T] [--x-label L] [--y-label L]
//            [--log-y]
// The CSV has a header row and plain comma-separated fields (no quoting). One curve per --y column, or, with
// --group, one per distinct value of that column (in order of first appearance; then only one --y column).
// Cells that are not numbers are left out. Exit codes: 0, 1 bad input, 2 usage.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "eval/report.h"
#include "io/error.h"

namespace {

std::vector<std::string> Split(const std::string& line) {
    std::vector<std::string> out;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
        if (!cell.empty() && cell.back() == '\r') cell.pop_back();
        out.push_back(cell);
    }
    if (!line.empty() && line.back() == ',') out.emplace_back();
    return out;
}

double Number(const std::string& s) {
    char* end = nullptr;
    const double v = std::strtod(s.c_str(), &end);
    return (s.empty() || *end != '\0') ? NAN : v;
}

int Column(const std::vector<std::string>& header, const std::string& name, const std::string& csv) {
    for (size_t i = 0; i < header.size(); ++i)
        if (header[i] == name) return static_cast<int>(i);
    throw gh::Error(csv + ": no column '" + name + "'");
}

int Usage() {
    std::cerr << "usage: plot_csv IN.csv OUT.png --x COL --y COL[,COL...] [--group COL] [--title T] "
                 "[--x-label L] [--y-label L] [--log-y]\n";
    return 2;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> pos;
    std::map<std::string, std::string> opt;
    bool log_y = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--log-y") {
            log_y = true;
        } else if (a.rfind("--", 0) == 0) {
            if (i + 1 >= argc) return Usage();
            opt[a.substr(2)] = argv[++i];
        } else {
            pos.push_back(a);
        }
    }
    for (const auto& [k, v] : opt)
        if (k != "x" && k != "y" && k != "group" && k != "title" && k != "x-label" && k != "y-label")
            return Usage();
    if (pos.size() != 2 || !opt.count("x") || !opt.count("y")) return Usage();
    const std::string& csv = pos[0];
    try {
        std::ifstream in(csv);
        if (!in) throw gh::Error(csv + ": cannot open");
        std::string line;
        if (!std::getline(in, line)) throw gh::Error(csv + ": empty file");
        const std::vector<std::string> header = Split(line);
        const int xc = Column(header, opt["x"], csv);
        std::vector<int> ycs;
        for (const std::string& y : Split(opt["y"])) ycs.push_back(Column(header, y, csv));
        const int gc = opt.count("group") ? Column(header, opt["group"], csv) : -1;
        if (gc >= 0 && ycs.size() != 1) throw gh::Error("--group takes one --y column");
        std::vector<gh::eval::LineSeries> series;
        std::map<std::string, size_t> by_group;
        if (gc < 0)
            for (const std::string& y : Split(opt["y"])) series.push_back({y, {}, {}});
        while (std::getline(in, line)) {
            if (line.empty()) continue;
            const std::vector<std::string> row = Split(line);
            if (row.size() != header.size())
                throw gh::Error(csv + ": a row has " + std::to_string(row.size()) + " fields, the header " +
                                std::to_string(header.size()));
            for (size_t k = 0; k < ycs.size(); ++k) {
                size_t s = k;
                if (gc >= 0) {
                    auto it = by_group.find(row[gc]);
                    if (it == by_group.end()) {
                        it = by_group.emplace(row[gc], series.size()).first;
                        series.push_back({row[gc], {}, {}});
                    }
                    s = it->second;
                }
                const double x = Number(row[xc]), y = Number(row[ycs[k]]);
                if (std::isfinite(x) && std::isfinite(y)) {
                    series[s].x.push_back(x);
                    series[s].y.push_back(y);
                }
            }
        }
        // A --group value with no numbers in the --y column (another run's metric) gets no legend entry.
        std::vector<gh::eval::LineSeries> drawn;
        for (auto& s : series)
            if (!s.x.empty()) drawn.push_back(std::move(s));
        const std::string png = gh::eval::EncodeLineChart(
            drawn, opt.count("title") ? opt["title"] : csv, opt.count("x-label") ? opt["x-label"] : opt["x"],
            opt.count("y-label") ? opt["y-label"] : opt["y"], log_y);
        const std::string tmp = pos[1] + ".tmp";
        {
            std::ofstream out(tmp, std::ios::binary);
            out.write(png.data(), static_cast<std::streamsize>(png.size()));
            if (!out) throw gh::Error(pos[1] + ": cannot write");
        }
        if (std::rename(tmp.c_str(), pos[1].c_str()) != 0) throw gh::Error(pos[1] + ": cannot write");
    } catch (const std::exception& e) {
        std::cerr << "plot_csv: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
