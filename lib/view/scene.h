// What gsview shows: a Gaussian PLY, optionally animated — per-frame means and rotations from a seq.npz
// (`animate --export-npz`), or skinned here from a motion.npz / pose.npz through lib/anim exactly as
// `animate` does — plus the body mesh of each frame (when the body model is found) and the part colours of
// smpl2gs PLYs. No OpenGL here.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "splat/rasterize.h"

namespace gh::view {

struct SceneOptions {
    std::string input;        // Gaussian PLY
    std::string seq_path;     // seq.npz: means (T,N,3), rotations (T,N,4), fps; poses/trans move the mesh
    std::string motion_path;  // AMASS-style motion.npz (animate --motion)
    std::string pose_path;    // pose.npz (animate --pose)
    std::string body_path;    // body model; empty: the PLY's `body` comment, else the default search
    double fps = 30;          // --motion / --pose sampling rate
    double seconds = 1.0;     // --pose: seconds per transition
    int64_t max_frames = 0;   // 0: all
    bool want_mesh = false;   // find the body model for the mesh even without --motion / --pose
};

class ViewScene {
  public:
    // Reads and checks every input; throws InputError naming the file and the field. A body model that is
    // needed only for the mesh and cannot be found leaves the scene without a mesh (mesh_note() says why).
    explicit ViewScene(const SceneOptions& options);
    ~ViewScene();
    ViewScene(const ViewScene&) = delete;
    ViewScene& operator=(const ViewScene&) = delete;

    int64_t num_gaussians() const;
    int64_t num_frames() const;  // 1 for a still PLY
    double fps() const;
    bool has_parts() const;  // the PLY has a `part` property
    bool has_mesh() const;
    const std::string& mesh_note() const;  // why has_mesh() is false

    // Moves to frame t (clamped to [0, num_frames)).
    void SetFrame(int64_t t);
    int64_t frame() const;

    // The current frame's Gaussians, in the PLY's colours or in smpl2gs's part colours (DC only).
    splat::GaussianView Gaussians(bool part_colours) const;
    // Centre of the current frame's bounding box (gsrender's default look-at).
    Eigen::Vector3d BoxCentre() const;
    // The current frame's body mesh in the PLY's frame: V×3 vertices, F×3 faces (empty without a mesh).
    const std::vector<float>& mesh_vertices() const;
    const std::vector<uint32_t>& mesh_faces() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

}  // namespace gh::view
