#include "refine/refine.h"

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"
#include "io/gaussian_ply.h"
#include "io/image.h"
#include "io/npz.h"
#include "optim/adam.h"
#include "refine/analytic_guidance.h"
#include "refine/focal_depth.h"
#include "refine/palette_guidance.h"
#include "refine/photometric_guidance.h"
#include "refine/prompts.h"
#include "refine/remote_guidance.h"
#include "splat/rasterize.h"

namespace gh::refine {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnStopSignal(int) { g_stop.store(true); }

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// A seed mixed into well-spread bits.
uint64_t Mix(uint64_t x) { return SplitMix64(x); }

std::string Format(const char* fmt, double v) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), fmt, v);
    return buf;
}

// "sdsrefine iteration N …" in a checkpoint's header: where a resume starts.
int64_t CheckpointIteration(const io::GaussianCloud& cloud, const std::string& path) {
    for (const std::string& c : cloud.comments) {
        if (c.rfind("sdsrefine iteration ", 0) == 0) {
            try {
                return std::stoll(c.substr(20));
            } catch (const std::exception&) {
                break;
            }
        }
    }
    throw InputError(path, "comment 'sdsrefine iteration'",
                     "is missing: not a checkpoint written by sdsrefine");
}

// The subject ⟨T⟩: --prompt; else --parts' appearance, else its text; else the PLY's own `appearance`, else
// `text` comment (smpl2gs copies them from pose.npz, so `smpl2gs - -o - | sdsrefine - -o OUT` needs neither).
std::string Subject(const SdsrefineOptions& o, const io::GaussianCloud& cloud) {
    if (!o.prompt.empty()) return o.prompt;
    if (o.parts_path.empty()) {
        for (const char* key : {"appearance ", "text "}) {
            for (const std::string& c : cloud.comments) {
                if (c.rfind(key, 0) == 0 && c.size() > std::char_traits<char>::length(key))
                    return c.substr(std::char_traits<char>::length(key));
            }
        }
        if (o.guide != GuideKind::kPhotometric) {
            throw UsageError(
                "a prompt is required: --prompt TEXT, --parts parts.npz, or a PLY whose header has a "
                "'text' comment (smpl2gs from a pose.npz with text)");
        }
        return "";
    }
    const io::Npz npz = io::ReadNpz(o.parts_path);
    const std::string appearance = npz.Has("appearance") ? npz.GetString("appearance") : "";
    if (!appearance.empty()) return appearance;
    if (!npz.Has("text")) throw InputError(o.parts_path, "key 'text'", "is missing (and no 'appearance')");
    return npz.GetString("text");
}

struct Params {
    std::vector<float*> values;
    std::vector<const float*> grads;
};

void AddAdamGroups(optim::Adam& adam, const SdsrefineOptions& o, const io::GaussianCloud& c) {
    const double geo = o.free_positions ? 1.0 : 0.0;
    const int K = c.num_sh();
    adam.AddGroup("means", c.size(), 3, geo * o.lr_mean);
    adam.AddGroup("scales", c.size(), 3, geo * o.lr_scale);
    adam.AddGroup("rotations", c.size(), 4, geo * o.lr_rotation);
    adam.AddGroup("opacities", c.size(), 1, o.lr_opacity);
    adam.AddGroup("colours", c.size(), 3 * K, o.lr_color);
    std::vector<float> scale(static_cast<size_t>(3 * K), static_cast<float>(o.sh_rest_factor));
    std::fill(scale.begin(), scale.begin() + 3, 1.0f);  // the DC term at the full rate
    adam.SetColumnScale(4, scale);
}

void CheckFinite(const splat::GaussianGradients& g, int64_t iteration) {
    const std::pair<const char*, const std::vector<float>*> arrays[] = {{"means", &g.means},
                                                                        {"scales", &g.log_scales},
                                                                        {"rotations", &g.quats},
                                                                        {"opacities", &g.opacities},
                                                                        {"colours", &g.sh}};
    for (const auto& [name, a] : arrays) {
        for (float v : *a) {
            if (!std::isfinite(v)) {
                throw Error("iteration " + std::to_string(iteration) + ": non-finite gradient of the " +
                            name + " (a guidance returned NaN/Inf or a parameter diverged)");
            }
        }
    }
}

std::string SnapshotDir(const SdsrefineOptions& o) {
    if (!o.snapshot_dir.empty()) return o.snapshot_dir;
    std::string base = o.output == "-" ? "sdsrefine" : o.output;
    if (base.size() > 4 && base.compare(base.size() - 4, 4, ".ply") == 0) base.resize(base.size() - 4);
    return base + "_snapshots";
}

}  // namespace

void RequestStop() { g_stop.store(true); }

void InstallStopHandlers() {
    struct sigaction sa {};
    sa.sa_handler = OnStopSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGTERM, &sa, nullptr);
}

GuideKind ParseGuideKind(const std::string& name) {
    if (name == "analytic") return GuideKind::kAnalytic;
    if (name == "photometric") return GuideKind::kPhotometric;
    if (name == "palette") return GuideKind::kPalette;
    if (name == "remote") return GuideKind::kRemote;
    throw UsageError("--guide: '" + name + "' is not one of analytic, photometric, palette, remote");
}

void SdsrefineOptions::Check() const {
    if (input.empty()) throw UsageError("an input PLY is required");
    if (output.empty()) throw UsageError("-o OUT.ply is required");
    if (input == "-" && !resume.empty())
        throw UsageError("--resume reads its Gaussians from the checkpoint, not stdin");
    if (!prompt.empty() && !parts_path.empty()) throw UsageError("give --prompt or --parts, not both");
    if (guide == GuideKind::kAnalytic && references.empty()) {
        throw UsageError("--guide analytic needs --reference REF.ply (the mode to converge to)");
    }
    if (guide != GuideKind::kAnalytic && !references.empty())
        throw UsageError("--reference is for --guide analytic");
    if (guide == GuideKind::kPhotometric && targets_dir.empty()) {
        throw UsageError("--guide photometric needs --targets DIR (a cameras.json and its images)");
    }
    if (guide != GuideKind::kPhotometric && !targets_dir.empty())
        throw UsageError("--targets is for --guide photometric");
    if (guide == GuideKind::kRemote && server.empty()) throw UsageError("--guide remote needs --server URL");
    if (guide != GuideKind::kRemote && (!server.empty() || remote_depth || remote_control))
        throw UsageError("--server, --remote-depth and --remote-control are for --guide remote");
    if (!(timeout_s > 0 && timeout_s <= 86400)) throw UsageError("--timeout must lie in (0, 86400] seconds");
    if (retries < 0 || retries > 20) throw UsageError("--retries must lie in [0, 20]");
    if (iterations < 1 || iterations > 10'000'000) throw UsageError("--iters must lie in [1, 10000000]");
    if (views < 1 || views > 64) throw UsageError("--views must lie in [1, 64]");
    CameraOptions c = cameras;
    c.size = size;
    c.Check();
    if (!(sds.guidance_scale > 0) || !std::isfinite(sds.guidance_scale))
        throw UsageError("--guidance-scale must be positive");
    if (!(sds.grad_clip >= 0)) throw UsageError("--grad-clip must be >= 0");
    for (const optim::Schedule* s : {&t_min, &t_max}) {
        for (double v : {s->start, s->end}) {
            if (!(v >= 0 && v <= 1))
                throw UsageError("--t-min/--t-max must lie in [0, 1] (fractions of the timesteps)");
        }
    }
    if (t_min.start > t_max.start || t_min.end > t_max.end)
        throw UsageError("--t-min must not exceed --t-max");
    for (double lr : {lr_color, lr_opacity, lr_mean, lr_scale, lr_rotation, sh_rest_factor}) {
        if (!(lr >= 0) || !std::isfinite(lr)) throw UsageError("learning rates must be finite and >= 0");
    }
    if (!(depth_weight >= 0) || !(depth_main_weight >= 0)) throw UsageError("depth weights must be >= 0");
    if (!(sigma > 0)) throw UsageError("--sigma must be positive");
    if (!(ssim_weight >= 0 && ssim_weight <= 1)) throw UsageError("--ssim-weight must lie in [0, 1]");
    if (snapshot_every < 0) throw UsageError("--snapshot-every must be >= 0");
    if (!background.allFinite() || background.minCoeff() < 0 || background.maxCoeff() > 1) {
        throw UsageError("--bg must be three values in [0, 1]");
    }
    if (output == "-" && snapshot_every > 0 && snapshot_dir.empty()) {
        throw UsageError("--snapshot-every with -o - needs --snapshot-dir");
    }
}

SdsrefineResult RunSdsrefine(const SdsrefineOptions& o) {
    o.Check();
    const auto t_start = Clock::now();
    if (!io::IsStdStream(o.output)) io::AtomicFile(o.output).CheckWritable();

    io::GaussianCloud cloud = io::ReadGaussianPly(o.resume.empty() ? o.input : o.resume);
    if (cloud.size() == 0)
        throw InputError(o.resume.empty() ? o.input : o.resume, "element 'vertex'", "holds no Gaussians");
    SdsrefineResult result;
    if (!o.resume.empty()) result.start_iteration = CheckpointIteration(cloud, o.resume);
    if (result.start_iteration >= o.iterations) {
        throw UsageError("--resume: the checkpoint is at iteration " +
                         std::to_string(result.start_iteration) + ", not below --iters " +
                         std::to_string(o.iterations));
    }
    const std::string subject = Subject(o, cloud);

    splat::RenderOptions ropt;
    const bool black = o.guide == GuideKind::kPhotometric && !o.background_set;
    ropt.background = black ? Eigen::Vector3f::Zero() : o.background;
    ropt.depth_outputs = false;

    // The guidance.
    std::unique_ptr<Guidance> guidance;
    AnalyticGuidance* analytic = nullptr;
    PhotometricGuidance* photometric = nullptr;
    switch (o.guide) {
        case GuideKind::kAnalytic: {
            AnalyticOptions a;
            for (const std::string& r : o.references) a.references.push_back(io::ReadGaussianPly(r));
            a.sigma = o.sigma;
            a.sds = o.sds;
            a.render = ropt;
            auto g = std::make_unique<AnalyticGuidance>(std::move(a));
            analytic = g.get();
            guidance = std::move(g);
            break;
        }
        case GuideKind::kPhotometric: {
            auto g =
                std::make_unique<PhotometricGuidance>(ReadPhotometricTargets(o.targets_dir), o.ssim_weight);
            photometric = g.get();
            guidance = std::move(g);
            break;
        }
        case GuideKind::kPalette: {
            if (cloud.binding.part.empty()) {
                throw InputError(o.input, "property 'part'",
                                 "is missing: --guide palette colours by body part");
            }
            Palette palette = PaletteFromText(subject, o.palette_path);
            std::string words;
            for (const auto& m : palette.matched) words += (words.empty() ? "" : ", ") + m;
            cli::Info("palette: " +
                      (words.empty() ? std::string("no colour words; the default colours") : words));
            guidance = std::make_unique<PaletteGuidance>(std::move(palette), cloud.binding.part);
            break;
        }
        case GuideKind::kRemote: {
            RemoteOptions r;
            r.endpoint =
                net::oip::Endpoint::Of(o.server, o.model, o.api_key_env, o.ca_file, o.timeout_s, o.retries);
            r.fp16 = o.fp16;
            r.json = o.json;
            r.send_depth = o.remote_depth;
            r.depth_weight = o.remote_depth_weight;
            r.sds = o.sds;
            if (o.remote_control) {
                // The skeleton is that of the pose the PLY was made in (its header), or of --mesh's body.
                const BoundMesh m =
                    LoadBoundMesh(cloud, o.resume.empty() ? o.input : o.resume, o.body_path, "");
                r.control_keypoints = m.keypoints;
            }
            guidance = std::make_unique<RemoteGuidance>(std::move(r));
            break;
        }
    }

    CameraOptions copt = o.cameras;
    copt.size = o.size;
    const FocusRegions regions = ComputeFocusRegions(cloud);
    if (copt.mode == CameraMode::kHybrid && !regions.has_parts) {
        cli::Warn(o.input + ": no part labels; hybrid cameras look at the whole body");
    }
    CameraSampler sampler(copt, regions);
    PromptOptions popt;
    popt.subject = subject;
    popt.view_suffix = o.view_suffix;
    popt.focal_prefix = o.focal_prefix;

    const bool densify = o.densify < 0 ? o.free_positions : o.densify == 1;
    const bool depth_on = o.focal_depth < 0 ? o.free_positions : o.focal_depth == 1;
    const double extent = regions.radius[int(Focus::kBody)];

    // The bound body mesh: the focal depth loss renders it, densify binds new Gaussians to it.
    std::unique_ptr<BoundMesh> mesh;
    std::unique_ptr<MeshDepthRenderer> depth_renderer;
    BodySurface surface;
    const std::string ply_path = o.resume.empty() ? o.input : o.resume;
    if (depth_on || densify) {
        if (cloud.binding.empty()) {
            if (depth_on) {
                throw InputError(
                    ply_path, "property 'bind_face'",
                    "is missing: the focal depth loss needs Gaussians bound to the body (smpl2gs "
                    "output), or pass --no-focal-depth");
            }
        } else {
            try {
                mesh = std::make_unique<BoundMesh>(LoadBoundMesh(cloud, ply_path, o.body_path, o.mesh_path));
            } catch (const InputError& e) {
                if (depth_on) throw;
                cli::Warn(std::string(e.what()) + "; new Gaussians copy their parent's binding");
            }
        }
        if (mesh) {
            surface.vertices = mesh->vertices;
            surface.faces = mesh->faces;
            if (depth_on) depth_renderer = std::make_unique<MeshDepthRenderer>(*mesh);
        }
    }
    ropt.depth_outputs = depth_on || guidance->WantsDepth();
    FocalDepthOptions fdo;
    fdo.lambda_main = o.depth_main_weight;
    FocalDepthWorkspace fdw;
    double depth_loss = 0;

    DensifyOptions dopt = o.densify_options;
    if (densify) {
        std::vector<float> largest(static_cast<size_t>(cloud.size()));
        for (int64_t i = 0; i < cloud.size(); ++i) {
            largest[i] = std::exp(std::max(
                {cloud.log_scales[3 * i], cloud.log_scales[3 * i + 1], cloud.log_scales[3 * i + 2]}));
        }
        std::nth_element(largest.begin(), largest.begin() + largest.size() / 2, largest.end());
        dopt.min_prune_scale = std::max(dopt.min_prune_scale, 4.0 * largest[largest.size() / 2]);
    }

    optim::Adam adam(optim::AdamOptions{0.9, 0.99, 1e-15});
    AddAdamGroups(adam, o, cloud);

    std::mt19937_64 rng(Mix(o.seed) ^ Mix(static_cast<uint64_t>(result.start_iteration)));
    splat::ViewBatch batch;
    std::vector<splat::RenderGradients> grad_outputs;
    splat::GaussianGradients grads;
    GuidanceResult gres;
    DensifyStats stats;
    std::vector<View> views;
    std::vector<splat::Camera> cams;
    const int T = guidance->NumTrainTimesteps();

    cli::Info("refining " + std::to_string(cloud.size()) + " Gaussians with " + guidance->Name() + ", " +
              std::to_string(o.iterations - result.start_iteration) + " iterations of " +
              std::to_string(o.views) + " views at " + std::to_string(o.size) + "²" +
              (o.free_positions ? ", positions free" : ""));
    auto write_state = [&](const std::string& path, int64_t iteration) {
        io::GaussianCloud out = cloud;
        out.comments.erase(std::remove_if(out.comments.begin(), out.comments.end(),
                                          [](const std::string& c) { return c.rfind("sdsrefine ", 0) == 0; }),
                           out.comments.end());
        out.comments.push_back("sdsrefine iteration " + std::to_string(iteration) + " guide " +
                               guidance->Name());
        if (!subject.empty()) {
            std::string line = subject;
            std::replace(line.begin(), line.end(), '\n', ' ');
            out.comments.push_back("sdsrefine prompt " + line);
        }
        io::WriteGaussianPly(path, out);
    };
    auto snapshot = [&](int64_t iteration) {
        const std::string dir = SnapshotDir(o);
        io::StagedFolder stage(dir);
        const int count = 8, s = std::max(32, o.size / 2);
        CameraOptions small = copt;
        small.size = s;
        CameraSampler turn(small, regions);
        const std::vector<View> tv = turn.Turntable(count);
        std::vector<float> strip(static_cast<size_t>(count) * s * s * 3);
        for (int k = 0; k < count; ++k) {
            const splat::RenderOutput r = splat::Render(splat::ViewOf(cloud), tv[k].camera, ropt);
            for (int y = 0; y < s; ++y) {
                std::copy_n(&r.rgb[size_t(y) * s * 3], s * 3,
                            &strip[(size_t(y) * count * s + size_t(k) * s) * 3]);
            }
        }
        char name[64];
        std::snprintf(name, sizeof(name), "turntable_%07lld.png", static_cast<long long>(iteration));
        io::WritePng8(stage.File(name), count * s, s, 3, strip.data(), io::Transfer::kLinear);
        if (!gres.preview.empty()) {  // the model's x̂0 of this iteration's views, side by side
            const int pw = gres.preview_width, ph = gres.preview_height,
                      pn = static_cast<int>(gres.preview.size());
            std::vector<float> px(static_cast<size_t>(pn) * pw * ph * 3);
            for (int k = 0; k < pn; ++k)
                for (int y = 0; y < ph; ++y)
                    std::copy_n(&gres.preview[k][size_t(y) * pw * 3], pw * 3,
                                &px[(size_t(y) * pn * pw + size_t(k) * pw) * 3]);
            std::snprintf(name, sizeof(name), "x0_%07lld.png", static_cast<long long>(iteration));
            io::WritePng8(stage.File(name), pn * pw, ph, 3, px.data(), io::Transfer::kLinear);
        }
        write_state(stage.File("checkpoint.ply"), iteration);
        stage.Publish();
    };

    cli::Progress progress("refining", o.iterations - result.start_iteration, "it");
    double last_loss = 0;
    for (int64_t it = result.start_iteration + 1; it <= o.iterations; ++it) {
        const splat::GaussianView gv = splat::ViewOf(cloud);
        views = guidance->ProvidesViews() ? guidance->SampleViews(it, o.views, rng)
                                          : sampler.Sample(it, o.views, rng);
        const int B = static_cast<int>(views.size());
        cams.resize(B);
        for (int v = 0; v < B; ++v) cams[v] = views[v].camera;

        auto t0 = Clock::now();
        splat::RenderViews(gv, cams, ropt, &batch);
        result.render_seconds += Since(t0);

        GuidanceRequest req;
        req.width = cams[0].width;
        req.height = cams[0].height;
        req.iteration = it;
        req.negative_prompt = o.negative_prompt;
        req.gaussians = &gv;
        req.render_options = &ropt;
        req.views.resize(B);
        const double lo = o.t_min.At(it) * T, hi = o.t_max.At(it) * T;
        for (int v = 0; v < B; ++v) {
            GuidanceView& g = req.views[v];
            g.view = &views[v];
            g.rgb = batch.outputs[v].rgb.data();
            g.alpha = batch.outputs[v].alpha.data();
            if (ropt.depth_outputs) g.depth = batch.outputs[v].depth_expected.data();
            g.prompt = ViewPrompt(popt, views[v]);
            if (guidance->UsesTimesteps()) {
                const int a = std::clamp(static_cast<int>(std::ceil(lo)), 1, T - 1);
                const int b = std::clamp(static_cast<int>(std::floor(hi)), a, T - 1);
                g.timestep = std::uniform_int_distribution<int>(a, b)(rng);
            }
            g.seed = Mix(o.seed ^ Mix(static_cast<uint64_t>(it) * 64 + static_cast<uint64_t>(v)));
        }
        req.want_preview = o.snapshot_every > 0 && it % o.snapshot_every == 0;
        t0 = Clock::now();
        try {
            guidance->Evaluate(req, &gres);
        } catch (const Error& e) {
            // A model server that dies or answers garbage mid-run: keep what the run has earned. The state is
            // still that after iteration it − 1 (nothing of this iteration has been applied).
            progress.Finish();
            std::string kept;
            if (o.snapshot_every > 0 && it - 1 > result.start_iteration) {
                gres.preview.clear();
                snapshot(it - 1);
                kept = "; the last good state (iteration " + std::to_string(it - 1) + ") is in " +
                       SnapshotDir(o) + "/checkpoint.ply (continue with --resume)";
            } else if (o.snapshot_every > 0) {
                kept = "; no iteration finished, " + SnapshotDir(o) + " is as it was";
            } else {
                kept = "; nothing written (--snapshot-every K keeps checkpoints)";
            }
            throw Error(std::string(e.what()) + " at iteration " + std::to_string(it) + kept);
        }
        result.guidance_seconds += Since(t0);
        if (static_cast<int>(gres.grad_rgb.size()) != B)
            throw Error(guidance->Name() + ": wrong number of gradients");

        t0 = Clock::now();
        grad_outputs.resize(B);
        double loss = 0;
        for (int v = 0; v < B; ++v) {
            std::swap(grad_outputs[v].rgb, gres.grad_rgb[v]);  // both buffers stay allocated
            loss += gres.loss[v];
        }
        if (depth_on) {
            // λ1·L_fd per view, averaged over the batch like the guidance's terms (docs/sdsrefine.md).
            const auto td = Clock::now();
            depth_loss = 0;
            for (int v = 0; v < B; ++v) {
                std::vector<float>& g = grad_outputs[v].depth_expected;
                std::fill(g.begin(), g.end(), 0.0f);
                if (!g.empty() && g.size() != batch.outputs[v].depth_expected.size()) g.clear();
                const FocalDepthTerms terms =
                    FocalDepth(*depth_renderer, cams[v], batch.outputs[v].depth_expected, fdo,
                               o.depth_weight / B, &g, &fdw, ropt.near_plane);
                depth_loss += terms.total / B;
            }
            result.depth_seconds += Since(td);
        }
        if (!gres.grad_depth.empty()) {  // the guidance's own depth term (remote --remote-depth)
            for (int v = 0; v < B; ++v) {
                std::vector<float>& g = grad_outputs[v].depth_expected;
                const std::vector<float>& gd = gres.grad_depth[v];
                if (!depth_on || g.size() != gd.size()) g.assign(gd.size(), 0.0f);
                for (size_t i = 0; i < gd.size(); ++i) g[i] += gd[i];
            }
        }
        if (grads.means.size() != static_cast<size_t>(cloud.size()) * 3) {
            grads = {};
            grads.Resize(cloud.size(), cloud.sh_degree);
        } else {
            for (auto* a : {&grads.means, &grads.log_scales, &grads.quats, &grads.opacities, &grads.sh}) {
                std::fill(a->begin(), a->end(), 0.0f);
            }
        }
        splat::RenderViewsBackward(gv, cams, ropt, grad_outputs, &batch, &grads);
        CheckFinite(grads, it);
        if (densify && it <= dopt.densify_until) stats.Add(gv, cams, batch);
        adam.Step({cloud.means.data(), cloud.log_scales.data(), cloud.quats.data(), cloud.opacities.data(),
                   cloud.sh.data()},
                  {grads.means.data(), grads.log_scales.data(), grads.quats.data(), grads.opacities.data(),
                   grads.sh.data()});
        result.render_seconds += Since(t0);
        for (int v = 0; v < B; ++v) std::swap(grad_outputs[v].rgb, gres.grad_rgb[v]);
        last_loss = loss / B;

        const bool densify_now = densify && dopt.DensifyAt(it);
        const bool prune_now = densify && dopt.PruneOnlyAt(it);
        if (densify_now || prune_now) {
            std::vector<uint8_t> keep;
            int64_t appended = 0;
            const DensifyReport rep = Densify(
                dopt, prune_now && !densify_now, stats.MeanGradient(), extent, mesh ? &surface : nullptr,
                Mix(o.seed ^ static_cast<uint64_t>(it)), &cloud, &keep, &appended);
            adam.Reindex(keep, appended);
            stats.Reset(cloud.size());
            cli::Verbose("iteration " + std::to_string(it) + ": cloned " + std::to_string(rep.cloned) +
                         ", split " + std::to_string(rep.split) + ", pruned " + std::to_string(rep.pruned) +
                         " → " + std::to_string(rep.after) + " Gaussians");
        }
        {
            std::string detail = "loss " + Format("%.3g", last_loss);
            for (const auto& [k, v] : gres.diagnostics) detail += " " + k + " " + Format("%.3g", v);
            if (depth_on) detail += " focal_depth " + Format("%.3g", depth_loss);
            progress.SetDetail(detail);
        }
        if (o.log_every > 0 && (it % o.log_every == 0 || it == o.iterations)) {
            std::string line = "iteration " + std::to_string(it) + ": loss " + Format("%.4g", last_loss);
            for (const auto& [k, v] : gres.diagnostics) line += " " + k + " " + Format("%.4g", v);
            if (depth_on) line += " focal_depth " + Format("%.4g", depth_loss);
            line += " gaussians " + std::to_string(cloud.size());
            cli::Verbose(line);
        }
        if (o.snapshot_every > 0 && it % o.snapshot_every == 0) snapshot(it);
        progress.Advance();
        ++result.iterations;
        if (g_stop.load()) {
            progress.Finish();
            write_state(o.output, it);
            throw Error("interrupted at iteration " + std::to_string(it) + "; wrote the last good state to " +
                        o.output + " (resume with --resume " + o.output + ")");
        }
    }
    progress.Finish();
    write_state(o.output, o.iterations);

    // How close the result is, where there is an answer to compare with.
    if (analytic) {
        double sum = 0;
        const std::vector<View> tv = sampler.Turntable(8);
        for (const View& v : tv) {
            const splat::RenderOutput r = splat::Render(splat::ViewOf(cloud), v.camera, ropt);
            const std::vector<float> mode = analytic->Mode(v.camera);
            sum += Psnr(r.rgb.data(), mode.data(), static_cast<int64_t>(r.rgb.size()));
        }
        result.final_psnr = sum / tv.size();
    } else if (photometric) {
        double sum = 0;
        const PhotometricTargets& t = photometric->targets();
        for (size_t k = 0; k < t.views.size(); ++k) {
            const splat::RenderOutput r = splat::Render(splat::ViewOf(cloud), t.views[k].camera, ropt);
            sum += Psnr(r.rgb.data(), t.images[k].data(), static_cast<int64_t>(r.rgb.size()));
        }
        result.final_psnr = sum / t.views.size();
    }
    result.num_gaussians = cloud.size();
    result.last_loss = last_loss;
    result.seconds = Since(t_start);
    cli::Info("wrote " + std::to_string(cloud.size()) + " Gaussians to " + o.output +
              (result.final_psnr > 0 ? " (PSNR " + Format("%.2f", result.final_psnr) + " dB)" : "") + "; " +
              Format("%.1f", result.seconds) + " s (render+backward+Adam " +
              Format("%.1f", result.render_seconds) + " s, guidance " +
              Format("%.1f", result.guidance_seconds) + " s)");
    return result;
}

}  // namespace gh::refine
