// Writing a posed body mesh for other tools and viewers (binary PLY through OpenMesh, atomically).
#pragma once

#include <string>

#include "body/body_model.h"

namespace gh::body {

// Writes the triangle mesh with per-vertex part colours (PartColor). The file appears only once complete.
void WriteBodyMesh(const std::string& path, const RowMatrixX3d& vertices, const RowMatrixX3i& faces,
                   const std::vector<uint8_t>& part_labels);

}  // namespace gh::body
