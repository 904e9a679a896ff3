// Caption preprocessing, keyframe selection and the readers on fixtures written here in the distributed
// layouts: AMASS npz (checked through the body model's FK), HumanML3D / KIT-ML (texts/, index.csv, splits,
// M* mirrors, HumanML3D's per-subset trims and 20 fps resampling) and PoseScript's JSON files. The layouts
// follow EricGuo5513/HumanML3D raw_pose_processing and naver/posescript text2pose/data.py (docs/data.md).
#include "motion/readers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "body/body_model.h"
#include "io/error.h"
#include "io/npz.h"
#include "scratch.h"

namespace gh::motion {
namespace {

TEST(Preprocess, RemovesTemporalMarkersAndUnifiesTheSubject) {
    EXPECT_EQ(PreprocessCaption("A man walks forward, then turns around."),
              "a person walks forward, turns around");
    EXPECT_EQ(PreprocessCaption("first the person raises the left arm and then waves"),
              "a person raises the left arm and waves");
    EXPECT_EQ(PreprocessCaption("Someone starts to jump. After that he sits down"),
              "a person jumps. the person sits down");
    EXPECT_EQ(PreprocessCaption("she finally puts her hands on her hips"),
              "a person puts the hands on the hips");
    EXPECT_EQ(PreprocessCaption("kicks with the right leg"), "kicks with the right leg");
}

TEST(Keyframes, PeaksAreTheExtremesOfTheCycleAndIntervalsAreRegular) {
    // Joint 1 swings in triangles peaking at frames 10 (+3), 30 (−5), 50 (+4), 70 (−2); the mean is zero, so
    // the displacement peaks there, largest first: 30, 50, 10 (returned in frame order).
    std::vector<std::array<float, 72>> poses(80);
    const float peak[4] = {3, -5, 4, -2};
    for (int f = 0; f < 80; ++f) {
        poses[f].fill(0.f);
        poses[f][3] = peak[f / 20] * (1.f - std::abs(f % 20 - 10) / 10.f);
    }
    KeyframeOptions o;
    o.max = 3;
    EXPECT_EQ(SelectKeyframes(poses, 0, 80, 20, o), (std::vector<int>{10, 30, 50}));
    o.mode = "interval";
    o.interval_s = 0.5;
    EXPECT_EQ(SelectKeyframes(poses, 5, 80, 20, o), (std::vector<int>{5, 15, 25}));
    o.mode = "both";
    o.max = 2;
    EXPECT_EQ(SelectKeyframes(poses, 0, 80, 20, o), (std::vector<int>{0, 10, 30, 50}));
    EXPECT_TRUE(SelectKeyframes(poses, 60, 50, 20, o).empty());
}

TEST(Amass, SmplHToSmplInTheYUpWorld) {
    const std::string path = (gh::test::ScratchDir("motion_amass") / "fixture.npz").string();
    std::vector<double> poses(2 * 156, 0.0), trans = {1, 2, 3, 4, 5, 6};
    for (int k = 0; k < 156; ++k) poses[156 + k] = 0.001 * k;
    poses[0] = M_PI / 2;  // frame 0 upright in the Z-up world
    io::Npz npz;
    npz.Set("poses", io::Array::From<double>({2, 156}, poses));
    npz.Set("trans", io::Array::From<double>({2, 3}, trans));
    npz.Set("betas", io::Array::From<double>({16}, std::vector<double>(16, 0.5)));
    npz.Set("mocap_framerate", io::Array::From<double>({}, {120.0}));
    io::WriteNpz(path, npz);
    const AmassSequence s = ReadAmass(path);
    ASSERT_EQ(s.frames(), 2);
    EXPECT_EQ(s.fps, 120);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.poses[0][k], 0, 1e-7);
    for (int k = 3; k < 66; ++k) EXPECT_FLOAT_EQ(s.poses[1][k], static_cast<float>(0.001 * k));
    for (int k = 66; k < 72; ++k) EXPECT_EQ(s.poses[1][k], 0.f);  // SMPL hand joints zero
    // Z up → Y up about the pelvis: U·(t + J0) − J0 with U (x, y, z) → (x, z, −y).
    const Eigen::Vector3d j0 = s.pelvis;
    EXPECT_GT(j0.norm(), 0.05);  // the body model's pelvis is not at the origin
    EXPECT_NEAR(s.trans[0].x(), 1, 1e-6);
    EXPECT_NEAR(s.trans[0].y(), 3 + j0.z() - j0.y(), 1e-6);
    EXPECT_NEAR(s.trans[0].z(), -2 - j0.y() - j0.z(), 1e-6);
    EXPECT_FLOAT_EQ(s.betas[9], 0.5f);
    io::Npz bad;
    bad.Set("poses", io::Array::From<double>({2, 69}, std::vector<double>(138, 0.0)));
    bad.Set("mocap_framerate", io::Array::From<double>({}, {60.0}));
    io::WriteNpz(path, bad);
    try {
        ReadAmass(path);
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), path);
        EXPECT_EQ(e.field(), "key 'poses'");
    }
    std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

namespace fs = std::filesystem;

const body::BodyModel& Model() {
    static const body::BodyModel m = body::LoadBodyModel(std::string(GH_DATA_DIR) + "/body/anny_smpl.npz");
    return m;
}

void WriteText(const fs::path& path, const std::string& text) {
    fs::create_directories(path.parent_path());
    std::ofstream(path) << text;
}

// An AMASS SMPL-H file: frame f's joint-1 x angle is 0.01·f (so a frame is identified by its pose), the
// global orient upright in the Z-up world, a walk along +Y.
void WriteAmass(const fs::path& path, int frames, double fps) {
    fs::create_directories(path.parent_path());
    std::vector<double> poses(static_cast<size_t>(156 * frames), 0.0), trans(3 * frames, 0.0);
    for (int f = 0; f < frames; ++f) {
        poses[156 * f] = M_PI / 2;
        poses[156 * f + 3] = 0.01 * f;
        poses[156 * f + 70] = 0.3;  // an SMPL-H finger: dropped
        trans[3 * f + 1] = 0.01 * f;
        trans[3 * f + 2] = 0.9;
    }
    io::Npz npz;
    npz.Set("poses", io::Array::From<double>({frames, 156}, poses));
    npz.Set("trans", io::Array::From<double>({frames, 3}, trans));
    npz.Set("betas", io::Array::From<double>({16}, std::vector<double>(16, 0.0)));
    npz.Set("mocap_framerate", io::Array::From<double>({}, {fps}));
    npz.Set("gender", io::Array::FromStrings({}, {"male"}));
    io::WriteNpz(path.string(), npz);
}

// The AMASS frame a sample's pose came from (joint 1's x angle / 0.01).
// (joint 2's for a mirror, which moves the left hip's rotation to the right hip.)
int FrameOf(const RealSample& s) { return static_cast<int>(std::lround((s.pose[3] + s.pose[6]) / 0.01)); }

TEST(Amass, TheConvertedBodyLandsWhereTheAmassBodyIsThroughFk) {
    // A tilted, turned root and a shape whose pelvis is far from the origin: the posed joints of the Y-up
    // reading equal U × the posed joints of the Z-up original, every joint.
    const std::string path = (gh::test::ScratchDir("motion_amass") / "fk.npz").string();
    std::vector<double> poses(156, 0.0);
    const double orient[3] = {1.2, 0.3, -0.4}, tr[3] = {0.5, -1.5, 0.95};
    for (int k = 0; k < 3; ++k) poses[k] = orient[k];
    poses[3 * 16 + 2] = -1.0;  // left shoulder
    poses[3 * 4] = 0.7;        // left knee
    std::vector<double> betas = {1.5, -1.0, 0.5, 0, 0, 0, 0, 0, 0, 0};
    io::Npz npz;
    npz.Set("poses", io::Array::From<double>({1, 156}, poses));
    npz.Set("trans", io::Array::From<double>({1, 3}, {tr[0], tr[1], tr[2]}));
    npz.Set("betas", io::Array::From<double>({10}, betas));
    npz.Set("mocap_framerate", io::Array::From<double>({}, {60.0}));
    io::WriteNpz(path, npz);
    const AmassSequence s = ReadAmass(path, &Model());

    body::BodyPose zup;
    for (int k = 0; k < 66; ++k) zup.axis_angle[k] = poses[k];
    zup.betas = betas;
    zup.trans = Eigen::Vector3d(tr[0], tr[1], tr[2]);
    const body::RowMatrixX3d want = (body::PoseBody(Model(), zup).smpl_joints() * ZUpToYUp().transpose());

    body::BodyPose yup;
    for (int k = 0; k < 72; ++k) yup.axis_angle[k] = s.poses[0][k];
    yup.betas = std::vector<double>(s.betas.begin(), s.betas.end());
    yup.trans = s.trans[0].cast<double>();
    const body::RowMatrixX3d got = body::PoseBody(Model(), yup).smpl_joints();
    ASSERT_EQ(got.rows(), 24);
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-5) << "got\n" << got << "\nwant\n" << want;
    EXPECT_NEAR((s.pelvis - PelvisRestJoint(Model(), s.betas)).norm(), 0, 1e-12);
    fs::remove_all(fs::path(path).parent_path());
}

// HumanML3D as distributed: index.csv (header, ./pose_data/…npy sources, new_name with .npy), texts/<id>.txt
// "caption#tokens#start#end", train/val/test.txt with M-prefixed mirrors, clips cut at 20 fps after the
// subset trim (MPI_HDM05: 3 s).
struct HumanMl3dFixture {
    fs::path root = gh::test::ScratchDir("motion_hml3d");
    fs::path amass = root / "amass", hml = root / "HumanML3D";
    HumanMl3dFixture() {
        fs::remove_all(root);
        WriteAmass(amass / "KIT/3/kick_high_left02_poses.npz", 200, 100);            // down-sampled by 5
        WriteAmass(amass / "MPI_HDM05/bk/HDM_bk_01-01_01_120_poses.npz", 600, 120);  // by 6, trim 60
        WriteText(hml / "index.csv",
                  "source_path,start_frame,end_frame,new_name\n"
                  "./pose_data/KIT/3/kick_high_left02_poses.npy,4,30,000000.npy\n"
                  "./pose_data/MPI_HDM05/bk/HDM_bk_01-01_01_120_poses.npy,0,20,000001.npy\n"
                  "./pose_data/humanact12/humanact12/P01G01R01F0069T0143A0102.npy,0,40,000002.npy\n");
        WriteText(hml / "texts/000000.txt",
                  "a man kicks with his left leg.#a/DET man/NOUN kick/VERB with/ADP his/DET left/ADJ "
                  "leg/NOUN#0.0#0.0\n"
                  "then he raises his arms#then/ADV he/PRON raise/VERB his/DET arm/NOUN#0.5#1.0\n");
        WriteText(hml / "texts/M000000.txt",
                  "a man kicks with his right leg.#a/DET man/NOUN kick/VERB with/ADP his/DET right/ADJ "
                  "leg/NOUN#nan#nan\n");
        WriteText(hml / "texts/000001.txt", "someone bows#someone/PRON bow/VERB#0.0#0.0\n");
        WriteText(hml / "texts/000002.txt", "a person jumps#a/DET person/NOUN jump/VERB#0.0#0.0\n");
        WriteText(hml / "train.txt", "000000\nM000000\n");
        WriteText(hml / "val.txt", "000002\n");
        WriteText(hml / "test.txt", "000001\n");
    }
    ~HumanMl3dFixture() { fs::remove_all(root); }
};

KeyframeOptions EveryTenthFrame() {
    KeyframeOptions k;
    k.mode = "interval";
    k.interval_s = 0.5;  // 10 frames at 20 fps
    k.max = 3;
    return k;
}

TEST(HumanMl3d, ClipsCaptionsSplitsMirrorsAndTrims) {
    HumanMl3dFixture fx;
    BadInput bad;
    const auto got = ReadHumanMl3d(fx.hml.string(), fx.amass.string(), "humanml3d", EveryTenthFrame(), &bad);
    // 000000: clip frames 4..30 at 20 fps = AMASS frames 20, 25, … (every 5th of 100 fps); caption 1 is the
    // whole clip (keyframes 0, 10, 20 → AMASS 20, 70, 120), caption 2 is 0.5–1.0 s (clip 10..20 → AMASS 70,
    // 120 is past 20). M000000 mirrors it ("nan#nan" = the whole clip). 000001 is MPI_HDM05: 3 s (60 clip
    // frames) trimmed first, so clip frame 0 is AMASS frame 60·6 = 360. humanact12 (000002) is no AMASS clip.
    std::vector<std::string> sources;
    for (const auto& s : got) sources.push_back(s.source + " " + s.split + " " + std::to_string(FrameOf(s)));
    EXPECT_EQ(sources,
              (std::vector<std::string>{"humanml3d:000000@f0 train 20", "humanml3d:000000@f10 train 70",
                                        "humanml3d:000000@f20 train 120", "humanml3d:000000@f10 train 70",
                                        "humanml3d:M000000@f0 train 20", "humanml3d:M000000@f10 train 70",
                                        "humanml3d:M000000@f20 train 120", "humanml3d:000001@f0 test 360",
                                        "humanml3d:000001@f10 test 420"}));
    ASSERT_EQ(got.size(), 9u);
    EXPECT_EQ(got[0].text, "a person kicks with the left leg");
    EXPECT_EQ(got[3].text, "a person raises the arms");  // "then" removed, the subject unified
    // The mirror: joint 1 (left hip) becomes joint 2 (right hip) with y, z negated.
    std::array<float, 72> m = got[0].pose;
    MirrorPose(m.data(), m.data());
    EXPECT_EQ(got[4].pose, m);
    EXPECT_FLOAT_EQ(got[4].pose[6], got[0].pose[3]);
    for (int k = 66; k < 72; ++k) EXPECT_EQ(got[0].pose[k], 0.f);  // the SMPL-H hands dropped
    EXPECT_EQ(bad.skipped, 0);

    // KIT-ML in the same layout: the same reader, its own source name.
    const auto kit = ReadHumanMl3d(fx.hml.string(), fx.amass.string(), "kitml", EveryTenthFrame(), &bad);
    ASSERT_EQ(kit.size(), got.size());
    EXPECT_EQ(kit[0].source, "kitml:000000@f0");
}

TEST(HumanMl3d, BadInputNamesTheFileAndLineOrIsSkipped) {
    auto expect_error = [](const HumanMl3dFixture& fx, const std::string& file, const std::string& field,
                           const std::string& message) {
        BadInput bad;
        try {
            ReadHumanMl3d(fx.hml.string(), fx.amass.string(), "humanml3d", EveryTenthFrame(), &bad);
            ADD_FAILURE() << "no error for " << file;
        } catch (const InputError& e) {
            EXPECT_EQ(e.file(), file);
            EXPECT_EQ(e.field(), field);
            EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
        }
    };
    {
        HumanMl3dFixture fx;
        WriteText(fx.hml / "texts/000001.txt",
                  "someone bows#someone/PRON bow/VERB#0.0#0.0\nno hashes here\n");
        expect_error(fx, (fx.hml / "texts/000001.txt").string(), "line 2", "caption#tokens#start#end");
        BadInput skip{true, 0};
        const auto got =
            ReadHumanMl3d(fx.hml.string(), fx.amass.string(), "humanml3d", EveryTenthFrame(), &skip);
        EXPECT_EQ(skip.skipped, 1);
        EXPECT_EQ(got.size(), 7u);  // 000001's clip dropped whole
    }
    {
        HumanMl3dFixture fx;
        fs::remove(fx.amass / "KIT/3/kick_high_left02_poses.npz");
        expect_error(fx, (fx.hml / "index.csv").string(), "line 2", "which does not exist");
    }
    {
        HumanMl3dFixture fx;
        WriteText(fx.hml / "index.csv",
                  "source_path,start_frame,end_frame,new_name\n./pose_data/a.npy,x,3,000000.npy\n");
        expect_error(fx, (fx.hml / "index.csv").string(), "line 2",
                     "source_path,start_frame,end_frame,new_name");
    }
    {
        HumanMl3dFixture fx;
        fs::remove(fx.hml / "texts/000001.txt");
        expect_error(fx, (fx.hml / "texts/000001.txt").string(), "", "is missing");
    }
}

// PoseScript as distributed: ids_2_dataset_sequence_and_frame_index_100k.json (id → ["AMASS", path under the
// AMASS root, frame of the original sequence]), posescript_human_6293.json (id → caption),
// posescript_auto_100k.json (id → list of captions), {train,val,test}_ids_100k.json (lists of integer ids).
TEST(PoseScript, StaticPosesWithHumanAndAutomaticCaptions) {
    const fs::path root = gh::test::ScratchDir("motion_posescript");
    fs::remove_all(root);
    WriteAmass(root / "amass/CMU/02/02_01_poses.npz", 50, 120);
    const fs::path ps = root / "posescript";
    WriteText(ps / "ids_2_dataset_sequence_and_frame_index_100k.json",
              R"({"0": ["AMASS", "CMU/02/02_01_poses.npz", 7], "1": ["AMASS", "CMU/02/02_01_poses.npz", 31],
                  "2": ["AMASS", "CMU/02/02_01_poses.npz", 40]})");
    WriteText(ps / "posescript_human_6293.json", R"({"0": "The person is kneeling on the left knee"})");
    WriteText(ps / "posescript_auto_100k.json",
              R"({"0": ["The left knee is bent."], "1": ["Someone raises both arms", "arms up"]})");
    WriteText(ps / "train_ids_100k.json", "[0, 2]");
    WriteText(ps / "val_ids_100k.json", "[1]");
    WriteText(ps / "test_ids_100k.json", "[]");
    BadInput bad;
    const auto got = ReadPoseScript(ps.string(), (root / "amass").string(), &bad);
    std::vector<std::string> rows;
    for (const auto& s : got)
        rows.push_back(s.source + " " + s.split + " " + std::to_string(FrameOf(s)) + " " + s.text);
    // id 2 has no caption: left out, as PoseScript's loader does.
    EXPECT_EQ(rows, (std::vector<std::string>{"posescript:0 train 7 a person is kneeling on the left knee",
                                              "posescript:0 train 7 the left knee is bent",
                                              "posescript:1 val 31 a person raises both arms",
                                              "posescript:1 val 31 arms up"}));
    WriteText(
        ps / "ids_2_dataset_sequence_and_frame_index_100k.json",
        R"({"0": ["AMASS", "CMU/02/02_01_poses.npz", 70], "1": ["AMASS", "CMU/02/missing_poses.npz", 1]})");
    try {
        ReadPoseScript(ps.string(), (root / "amass").string(), &bad);
        ADD_FAILURE();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), (ps / "ids_2_dataset_sequence_and_frame_index_100k.json").string());
        EXPECT_EQ(e.field(), "id 0");
        EXPECT_NE(std::string(e.what()).find("frame 70 lies outside"), std::string::npos) << e.what();
    }
    BadInput skip{true, 0};
    EXPECT_TRUE(ReadPoseScript(ps.string(), (root / "amass").string(), &skip).empty());
    EXPECT_EQ(skip.skipped, 3);  // id 0's frame, id 1's file, id 2 (train) missing from the ids file
    fs::remove_all(root);
}

}  // namespace
}  // namespace gh::motion
