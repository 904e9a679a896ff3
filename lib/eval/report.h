// Presenting metrics.json: a Markdown table and a PNG bar chart of per-part values.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace gh::eval {

// Insertion-ordered, so parts stay in P order in metrics.json and the reports.
using Json = nlohmann::ordered_json;

// Every number at the top level and one level down (`part_fid.head`), then the 6×6 leakage matrix when
// present, then the protocol as a footnote line.
std::string MarkdownReport(const Json& metrics);

// A bar chart of `values` ({"head": 1.2, …}, in P order) titled `title`, as PNG bytes (the caller writes
// them atomically with the other outputs).
std::string EncodeBarChart(const Json& values, const std::string& title);

}  // namespace gh::eval
