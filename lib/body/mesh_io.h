// Triangle meshes in and out: the posed body mesh for other tools and viewers (binary PLY through io/ply,
// atomically), and user meshes (held objects, scans) read through OpenMesh in whatever format they come in.
#pragma once

#include <string>
#include <vector>

#include "body/body_model.h"

namespace gh::body {

// Writes the triangle mesh as binary PLY: vertex x/y/z (float), red/green/blue (uchar, PartColor) and part
// (uchar, the part index), face vertex_indices (uchar count, int). Face i of the file is row i of `faces`,
// so a Gaussian's bind_face indexes it. The file appears only once complete.
void WriteBodyMesh(const std::string& path, const RowMatrixX3d& vertices, const RowMatrixX3i& faces,
                   const std::vector<uint8_t>& part_labels);

struct TriangleMesh {
    RowMatrixX3d vertices;
    RowMatrixX3i faces;
    // RGB in [0, 1] as the file gives them (OpenMesh's vertex / face colour options): one row per vertex, or
    // one per triangle (a polygon's colour on each triangle of its fan); empty when the file has none.
    RowMatrixX3d vertex_colors;
    RowMatrixX3d face_colors;
};

// Reads OBJ, OFF, STL (ascii or binary) or PLY by extension; polygons are triangulated as fans. Colours are
// read where the format has them (OBJ `v x y z r g b`, COFF, PLY red/green/blue on vertices or faces; never
// STL). Throws InputError naming the file when it cannot be read, holds no triangle, or has non-finite
// coordinates.
TriangleMesh ReadTriangleMesh(const std::string& path);

}  // namespace gh::body
