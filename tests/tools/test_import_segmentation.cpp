// import_segmentation end to end: a small generated example of each format is imported and the
// written segmentation folder is compared pixel by pixel with the foreground the example was
// drawn with; bad input of each kind is refused with one line naming the problem.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "common/run_tool.hpp"
#include "lapfov/data/segmentation_folder.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using lapfov::testing::Capture;
using lapfov::testing::ToolRun;

ToolRun run(const std::string& args, Capture capture = Capture::kStderr) {
  const fs::path log = lapfov::testing::process_temp_dir() / "lapfov_impseg.log";
  return lapfov::testing::run_command(lapfov::testing::bin("import_segmentation " + args), log,
                                      capture);
}

// A textured RGB test image, different per seed (stored BGR on disk as OpenCV writes it).
cv::Mat test_image(int w, int h, int seed) {
  cv::Mat rgb(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      rgb.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>(10 * x + seed), static_cast<uchar>(7 * y + 3 * seed),
                    static_cast<uchar>(x * y + seed));
  return rgb;
}

void write_rgb(const fs::path& p, const cv::Mat& rgb) {
  fs::create_directories(p.parent_path());
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite(p.string(), bgr));
}

void write_raw(const fs::path& p, const cv::Mat& m) {
  fs::create_directories(p.parent_path());
  ASSERT_TRUE(cv::imwrite(p.string(), m));
}

void write_text(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string base64(const std::vector<uchar>& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t v = (bytes[i] << 16) | ((i + 1 < bytes.size() ? bytes[i + 1] : 0) << 8) |
                            (i + 2 < bytes.size() ? bytes[i + 2] : 0);
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? k[v & 63] : '=';
  }
  return out;
}

class ImportSegmentation : public lapfov::testing::DirTest {
 protected:
  ImportSegmentation() : DirTest("lapfov_impseg_") {}

  // Imports and checks every written sample against `expected` (id -> mask 0/1, image).
  void expect_import(const std::string& args, const std::string& out,
                     const std::map<std::string, std::pair<cv::Mat, cv::Mat>>& expected,
                     const std::string& summary_part) {
    const ToolRun r = run(args + " --out " + p(out));
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find(summary_part), std::string::npos) << r.output;
    lapfov::data::SegmentationFolder set(p(out));
    ASSERT_EQ(set.size(), expected.size()) << r.output;
    for (size_t i = 0; i < set.size(); ++i) {
      const auto s = set.load(i);
      const auto e = expected.find(s.id);
      ASSERT_NE(e, expected.end()) << "unexpected id " << s.id;
      ASSERT_EQ(s.mask.size(), e->second.first.size()) << s.id;
      EXPECT_EQ(cv::countNonZero(s.mask != e->second.first), 0) << s.id;
      EXPECT_EQ(cv::countNonZero(s.mask), cv::countNonZero(e->second.first)) << s.id;
      cv::Mat diff;
      cv::absdiff(s.image, e->second.second, diff);
      EXPECT_EQ(cv::countNonZero(diff.reshape(1)), 0) << s.id << ": image not copied exactly";
    }
  }
  void expect_error(const std::string& args, const std::string& needle) {
    const ToolRun r = run(args);
    EXPECT_EQ(r.code, 2) << args << "\n" << r.output;
    EXPECT_NE(r.output.find(needle), std::string::npos)
        << "expected '" << needle << "' in: " << r.output;
    EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1)
        << "one line expected: " << r.output;
    EXPECT_FALSE(fs::exists(dir_ / "x" / "images")) << args << ": a refused import wrote images";
  }
  // expect_error on `--format <format> --input <input> [<more>] --out x`.
  void expect_refused(const std::string& format, const std::string& input,
                      const std::string& needle, const std::string& more = "") {
    expect_error("--format " + format + " --input " + input + (more.empty() ? "" : " " + more) +
                     " --out " + p("x"),
                 needle);
  }
};

}  // namespace

// ---------------------------------------------------------------- EndoVis 2017
TEST_F(ImportSegmentation, EndoVis17PerInstrumentMasksUnion) {
  const fs::path ds = dir_ / "ev17" / "instrument_dataset_1";
  const int w = 20, h = 16;
  std::map<std::string, std::pair<cv::Mat, cv::Mat>> all, right_only;
  for (int f = 0; f < 2; ++f) {
    const std::string name = "frame00" + std::to_string(f) + ".png";
    const cv::Mat img = test_image(w, h, f);
    write_rgb(ds / "left_frames" / name, img);
    cv::Mat left = cv::Mat::zeros(h, w, CV_8UC1), right = left.clone(), other = left.clone();
    left(cv::Rect(1, 1, 4, 3)).setTo(10);  // shaft, wrist, clasper part values
    left(cv::Rect(5, 1, 2, 3)).setTo(20);
    left(cv::Rect(7, 1, 1 + f, 3)).setTo(30);
    right(cv::Rect(12, 8, 5, 6)).setTo(255);
    other(cv::Rect(0, 14, 20, 2)).setTo(255);  // not an instrument by default
    write_raw(ds / "ground_truth" / "Left_Prograsp_Forceps_labels" / name, left);
    write_raw(ds / "ground_truth" / "Right_Prograsp_Forceps_labels" / name, right);
    write_raw(ds / "ground_truth" / "Other_labels" / name, other);
    const std::string id = "instrument_dataset_1_frame00" + std::to_string(f);
    all[id] = {((left > 0) | (right > 0)) / 255, img};
    right_only[id] = {right / 255, img};
  }
  expect_import("--format endovis17 --input " + p("ev17"), "out_all", all,
                "2 images (2 with instrument)");
  expect_import("--format endovis17 --input " + ds.string() + " --labels right_prograsp_forceps",
                "out_right", right_only, "classes: Right_Prograsp_Forceps");

  expect_refused("endovis17", p("ev17"),
                 "unknown label 'Scissors'; available: Left_Prograsp_Forceps, Other, "
                 "Right_Prograsp_Forceps",
                 "--labels Scissors");
  fs::remove(ds / "ground_truth" / "Other_labels" / "frame001.png");
  expect_refused("endovis17", p("ev17"), "Other_labels/frame001.png: missing mask for image",
                 "--labels Other");
  write_raw(ds / "ground_truth" / "Left_Prograsp_Forceps_labels" / "frame001.png",
            cv::Mat::zeros(h + 1, w, CV_8UC1));
  expect_refused("endovis17", p("ev17"),
                 "frame001.png: mask size 20x17 differs from image size 20x16");
  EXPECT_FALSE(fs::exists(dir_ / "x" / "images" / "instrument_dataset_1_frame000.png"))
      << "a failed import must not leave half a folder";
  expect_refused("endovis17", p("nowhere"), "nowhere: input folder does not exist");
  fs::remove_all(ds / "ground_truth");
  expect_refused("endovis17", p("ev17"), "ground_truth: missing folder");
}

// ---------------------------------------------------------------- EndoVis 2018
TEST_F(ImportSegmentation, EndoVis18ColourCodedClasses) {
  const fs::path seq = dir_ / "ev18" / "seq_3";
  const int w = 24, h = 12;
  const cv::Mat img = test_image(w, h, 5);
  write_rgb(seq / "left_frames" / "frame000.png", img);
  cv::Mat lab(h, w, CV_8UC3, cv::Scalar(0, 0, 0));             // RGB here, written as BGR below
  lab(cv::Rect(0, 0, 6, 12)).setTo(cv::Scalar(255, 55, 0));    // kidney-parenchyma
  lab(cv::Rect(8, 2, 5, 3)).setTo(cv::Scalar(0, 255, 0));      // instrument-shaft
  lab(cv::Rect(13, 2, 2, 3)).setTo(cv::Scalar(125, 255, 12));  // instrument-wrist
  lab(cv::Rect(15, 2, 2, 3)).setTo(cv::Scalar(0, 255, 255));   // instrument-clasper
  lab(cv::Rect(20, 8, 3, 3)).setTo(cv::Scalar(187, 155, 25));  // thread
  lab.at<cv::Vec3b>(11, 23) = cv::Vec3b(1, 2, 3);              // no class
  write_rgb(seq / "labels" / "frame000.png", lab);
  write_text(seq / "labels.json",
             R"([{"name": "background-tissue", "color": [0, 0, 0], "classid": 0},
                 {"name": "instrument-shaft", "color": [0, 255, 0], "classid": 1},
                 {"name": "instrument-clasper", "color": [0, 255, 255], "classid": 2},
                 {"name": "instrument-wrist", "color": [125, 255, 12], "classid": 3},
                 {"name": "kidney-parenchyma", "color": [255, 55, 0], "classid": 4},
                 {"name": "thread", "color": [187, 155, 25], "classid": 6}])");
  cv::Mat fg = cv::Mat::zeros(h, w, CV_8UC1);
  fg(cv::Rect(8, 2, 9, 3)).setTo(1);
  expect_import("--format endovis18 --input " + p("ev18"), "out", {{"seq_3_frame000", {fg, img}}},
                "1 mask pixels of no class");
  cv::Mat thread = cv::Mat::zeros(h, w, CV_8UC1);
  thread(cv::Rect(20, 8, 3, 3)).setTo(1);
  expect_import("--format endovis18 --input " + seq.string() + " --labels thread", "out_thread",
                {{"seq_3_frame000", {thread, img}}}, "classes: thread");

  write_text(seq / "labels.json", R"([{"name": "x", "color": [0, 0, 0], "classid": 0},)");
  expect_refused("endovis18", p("ev18"), "labels.json: malformed JSON: parse error at line 1");
  fs::remove(seq / "labels.json");
  expect_refused("endovis18", p("ev18"), "seq_3/labels.json: missing");
}

// ---------------------------------------------------------------- CholecSeg8k
TEST_F(ImportSegmentation, CholecSeg8kWatershedAndColourMasks) {
  const fs::path clip = dir_ / "cholec" / "video01" / "video01_00080";
  const int w = 16, h = 10;
  const cv::Mat img0 = test_image(w, h, 1), img1 = test_image(w, h, 2);
  write_rgb(clip / "frame_80_endo.png", img0);
  write_rgb(clip / "frame_81_endo.png", img1);
  // Watershed: grey classes, stored as three equal channels like the dataset's files.
  cv::Mat ws(h, w, CV_8UC1, cv::Scalar(50));  // black background
  ws(cv::Rect(0, 0, 8, 10)).setTo(21);        // liver
  ws(cv::Rect(9, 1, 3, 8)).setTo(31);         // grasper
  ws(cv::Rect(13, 5, 2, 2)).setTo(32);        // L-hook
  ws(cv::Rect(1, 1, 2, 2)).setTo(22);         // gallbladder
  cv::Mat ws3;
  cv::cvtColor(ws, ws3, cv::COLOR_GRAY2BGR);
  write_raw(clip / "frame_80_endo_watershed_mask.png", ws3);
  // Colour mask only for frame 81.
  cv::Mat col(h, w, CV_8UC3, cv::Scalar(127, 127, 127));
  col(cv::Rect(2, 2, 4, 4)).setTo(cv::Scalar(170, 255, 0));     // grasper
  col(cv::Rect(10, 0, 6, 3)).setTo(cv::Scalar(255, 160, 165));  // gallbladder
  write_rgb(clip / "frame_81_endo_color_mask.png", col);
  cv::Mat fg0 = cv::Mat::zeros(h, w, CV_8UC1), fg1 = fg0.clone(), gb0 = fg0.clone(),
          gb1 = fg0.clone();
  fg0(cv::Rect(9, 1, 3, 8)).setTo(1);
  fg0(cv::Rect(13, 5, 2, 2)).setTo(1);
  fg1(cv::Rect(2, 2, 4, 4)).setTo(1);
  gb0(cv::Rect(1, 1, 2, 2)).setTo(1);
  gb1(cv::Rect(10, 0, 6, 3)).setTo(1);
  expect_import(
      "--format cholecseg8k --input " + p("cholec"), "out",
      {{"video01_00080_frame_000080", {fg0, img0}}, {"video01_00080_frame_000081", {fg1, img1}}},
      "classes: Grasper, L-hook Electrocautery");
  expect_import(
      "--format cholecseg8k --input " + clip.string() + " --labels gallbladder", "out_gb",
      {{"video01_00080_frame_000080", {gb0, img0}}, {"video01_00080_frame_000081", {gb1, img1}}},
      "classes: Gallbladder");

  expect_refused("cholecseg8k", p("cholec"),
                 "unknown label 'Hook'; available: Black Background, Abdominal Wall, Liver",
                 "--labels Hook");
  write_rgb(clip / "frame_82_endo.png", img0);
  expect_refused("cholecseg8k", p("cholec"),
                 "frame_82_endo_watershed_mask.png: missing mask for image");
}

// ---------------------------------------------------------------- LabelMe
TEST_F(ImportSegmentation, LabelMePolygonsRectanglesAndEmbeddedImages) {
  const fs::path lm = dir_ / "labelme";
  const int w = 30, h = 20;
  const cv::Mat img_a = test_image(w, h, 3), img_b = test_image(w, h, 4);
  write_rgb(lm / "a.png", img_a);
  json a = {
      {"version", "5.2.1"},
      {"imagePath", "a.png"},
      {"imageData", nullptr},
      {"imageWidth", w},
      {"imageHeight", h},
      {"shapes",
       {{{"label", "grasper"},
         {"points", {{2, 3}, {9, 3}, {9, 7}, {2, 7}}},
         {"shape_type", "polygon"}},
        {{"label", "grasper"}, {"points", {{20, 10}, {25, 18}}}, {"shape_type", "rectangle"}},
        {{"label", "liver"}, {"points", {{0, 15}, {5, 15}, {5, 19}}}, {"shape_type", "polygon"}},
        {{"label", "grasper"}, {"points", {{0, 0}, {29, 19}}}, {"shape_type", "line"}}}}};
  write_text(lm / "a.json", a.dump());
  // b: image only embedded (LabelMe's default), a triangle in the centre convention.
  cv::Mat bgr_b;
  cv::cvtColor(img_b, bgr_b, cv::COLOR_RGB2BGR);
  std::vector<uchar> png;
  cv::imencode(".png", bgr_b, png);
  json b = {{"imagePath", "b.png"},
            {"imageData", base64(png)},
            {"imageWidth", w},
            {"imageHeight", h},
            {"shapes", {{{"label", "grasper"}, {"points", {{10, 2}, {10, 12}, {20, 12}}}}}}};
  write_text(lm / "b.json", b.dump());
  cv::Mat fa = cv::Mat::zeros(h, w, CV_8UC1), fb = fa.clone();
  fa(cv::Rect(2, 3, 8, 5)).setTo(1);    // 2..9 x 3..7, outline included
  fa(cv::Rect(20, 10, 6, 9)).setTo(1);  // 20..25 x 10..18
  // Pixels (x, y) with 10 <= x, y <= 12 and y - 2 >= x - 10 (inside or on the outline).
  for (int y = 2; y <= 12; ++y)
    for (int x = 10; x <= 20; ++x)
      if (y - 2 >= x - 10) fb.at<uchar>(y, x) = 1;
  expect_import("--format labelme --input " + lm.string() + " --labels GRASPER", "out",
                {{"a", {fa, img_a}}, {"b", {fb, img_b}}}, "3 shapes, 1 of another kind skipped");

  a["shapes"][0]["points"][1] = {31, 3};
  write_text(lm / "a.json", a.dump());
  expect_refused("labelme", lm.string(),
                 "a.json: shape 0 ('grasper'): polygon vertex (31, 3) outside the 30x20 image");
  a["shapes"][0]["points"][1] = {9, 3};
  a["imageWidth"] = 31;
  write_text(lm / "a.json", a.dump());
  expect_refused("labelme", lm.string(),
                 "a.json: annotated size 31x20 differs from image size 30x20");
  write_text(lm / "a.json", "{\"shapes\": [");
  expect_refused("labelme", lm.string(), "a.json: malformed JSON");
}

// ---------------------------------------------------------------- CVAT for images 1.1
TEST_F(ImportSegmentation, CvatPolygonsWithALabelFilter) {
  const fs::path cv_dir = dir_ / "cvat";
  const int w = 20, h = 14;
  const cv::Mat img = test_image(w, h, 9);
  write_rgb(cv_dir / "imgs" / "f0.png", img);
  const std::string xml_head =
      "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<annotations>\n  <version>1.1</version>\n"
      "  <meta><task><labels>\n"
      "    <label><name>grasper</name><type>polygon</type></label>\n"
      "    <label><name>liver</name></label>\n"
      "    <label><name>hook</name></label>\n"
      "  </labels></task></meta>\n";
  const std::string image =
      "  <image id=\"0\" name=\"f0.png\" width=\"20\" height=\"14\">\n"
      "    <polygon label=\"grasper\" occluded=\"0\" source=\"manual\" "
      "points=\"2.00,2.00;8.00,2.00;8.00,6.00;2.00,6.00\" z_order=\"0\">\n"
      "      <attribute name=\"side\">left</attribute>\n    </polygon>\n"
      "    <polygon label=\"liver\" points=\"10,10;18,10;18,13\"/>\n"
      "    <box label=\"grasper\" xtl=\"0\" ytl=\"0\" xbr=\"5\" ybr=\"5\"/>\n"
      "    <tag label=\"grasper\" source=\"manual\"/>\n"
      "    <mask label=\"hook\" rle=\"1, 2, 3, 2\" left=\"12\" top=\"1\" width=\"4\" "
      "height=\"2\"/>\n"
      "  </image>\n";
  write_text(cv_dir / "annotations.xml", xml_head + image + "</annotations>\n");
  cv::Mat fg = cv::Mat::zeros(h, w, CV_8UC1);
  fg(cv::Rect(2, 2, 6, 4)).setTo(1);  // corner convention: pixels 2..7 x 2..5
  // hook mask: box 4x2 at (12,1), row-major runs 1 bg, 2 fg, 3 bg, 2 fg.
  fg.at<uchar>(1, 13) = fg.at<uchar>(1, 14) = 1;
  fg.at<uchar>(2, 14) = fg.at<uchar>(2, 15) = 1;
  expect_import("--format cvat --input " + (cv_dir / "annotations.xml").string() + " --images " +
                    (cv_dir / "imgs").string() + " --labels grasper,hook",
                "out", {{"f0", {fg, img}}}, "2 shapes, 1 of another kind skipped");

  expect_refused("cvat", (cv_dir / "annotations.xml").string(),
                 "unknown label 'clipper'; available: grasper, liver, hook",
                 "--images " + (cv_dir / "imgs").string() + " --labels grasper,clipper");
  write_text(cv_dir / "bad.xml", xml_head + "  <image id=\"0\" name=\"f0.png\">\n</annotations>\n");
  expect_refused("cvat", (cv_dir / "bad.xml").string(),
                 "bad.xml:10: malformed XML: </annotations> closes <image> (line 9)");
  write_text(cv_dir / "range.xml",
             xml_head +
                 "<image id=\"0\" name=\"f0.png\" width=\"20\" height=\"14\">"
                 "<polygon label=\"grasper\" points=\"2,2;21,2;2,6\"/></image></annotations>");
  expect_refused("cvat", (cv_dir / "range.xml").string(),
                 "polygon vertex (21, 2) outside the 20x14 image",
                 "--images " + (cv_dir / "imgs").string());
  expect_refused("cvat", (cv_dir / "annotations.xml").string(), "f0.png does not exist");
}

// CVAT for video 1.1: tracks of per-frame polygons on a video file; the frames with shapes become
// images (decoded exactly as the video decoder gives them), outside="1" shapes are not drawn.
TEST_F(ImportSegmentation, CvatForVideoTracksOnAVideoFile) {
  const fs::path vd = dir_ / "cvat_video";
  fs::create_directories(vd);
  const int w = 32, h = 24;
  const fs::path video = vd / "clip.avi";
  {
    cv::VideoWriter vw(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10,
                       cv::Size(w, h));
    ASSERT_TRUE(vw.isOpened());
    for (int k = 0; k < 5; ++k) {
      cv::Mat bgr;
      cv::cvtColor(test_image(w, h, 40 * k), bgr, cv::COLOR_RGB2BGR);
      vw.write(bgr);
    }
  }
  std::vector<cv::Mat> decoded;  // what the importer must copy: the decoder's frames, RGB
  {
    cv::VideoCapture cap(video.string());
    cv::Mat f;
    while (cap.read(f)) {
      cv::cvtColor(f, f, cv::COLOR_BGR2RGB);
      decoded.push_back(f.clone());
    }
  }
  ASSERT_EQ(decoded.size(), 5u);
  const std::string head =
      "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<annotations><version>1.1</version>\n"
      "<meta><task><labels><label><name>grasper</name></label><label><name>liver</name></label>"
      "</labels><original_size><width>32</width><height>24</height></original_size></task>"
      "</meta>\n";
  const std::string tracks =
      "<track id=\"0\" label=\"grasper\" source=\"manual\">\n"
      "  <polygon frame=\"1\" outside=\"0\" keyframe=\"1\" points=\"2,2;10,2;10,8;2,8\"/>\n"
      "  <polygon frame=\"3\" outside=\"0\" keyframe=\"1\" points=\"20,4;30,4;30,20;20,20\"/>\n"
      "</track>\n"
      "<track id=\"1\" label=\"grasper\" source=\"manual\">\n"
      "  <polygon frame=\"1\" outside=\"0\" keyframe=\"1\" points=\"0,16;6,16;6,24;0,24\"/>\n"
      "  <polygon frame=\"3\" outside=\"1\" keyframe=\"1\" points=\"0,16;6,16;6,24;0,24\"/>\n"
      "</track>\n"
      "<track id=\"2\" label=\"liver\" source=\"manual\">\n"
      "  <polygon frame=\"1\" outside=\"0\" keyframe=\"1\" points=\"12,12;20,12;20,20\"/>\n"
      "</track>\n";
  write_text(vd / "video.xml", head + tracks + "</annotations>\n");
  cv::Mat f1 = cv::Mat::zeros(h, w, CV_8UC1), f3 = cv::Mat::zeros(h, w, CV_8UC1);
  f1(cv::Rect(2, 2, 8, 6)).setTo(1);
  f1(cv::Rect(0, 16, 6, 8)).setTo(1);
  f3(cv::Rect(20, 4, 10, 16)).setTo(1);
  expect_import("--format cvat --input " + (vd / "video.xml").string() + " --images " +
                    video.string() + " --labels grasper",
                "out", {{"clip_000001", {f1, decoded[1]}}, {"clip_000003", {f3, decoded[3]}}},
                "3 shapes");

  const std::string xml = (vd / "video.xml").string();
  expect_refused("cvat", xml, "CVAT for video annotations need --images VIDEO");
  // Each broken video annotation file, refused with the reason.
  const std::string polygon = "<polygon outside=\"0\" points=\"2,2;10,2;10,8\" frame=";
  const std::pair<std::string, std::string> broken[] = {
      {head + "<track id=\"0\" label=\"grasper\">" + polygon + "\"9\"/></track></annotations>",
       "clip.avi ends before frame 9"},
      {head + "<track id=\"0\" label=\"grasper\">" + polygon + "\"1x\"/></track></annotations>",
       "frame must be a non-negative integer"},
      {head + tracks + "<image id=\"0\" name=\"f0.png\" width=\"32\" height=\"24\"/></annotations>",
       "both <image> and <track> elements"},
      {"<annotations><version>1.1</version>" + tracks + "</annotations>",
       "no meta/task/original_size"}};
  for (const auto& [text, reason] : broken) {
    SCOPED_TRACE(reason);
    write_text(vd / "broken.xml", text + "\n");
    expect_refused("cvat", (vd / "broken.xml").string(), reason, "--images " + video.string());
  }
}

// ---------------------------------------------------------------- COCO instances
TEST_F(ImportSegmentation, CocoPolygonsAndBothRleForms) {
  const fs::path co = dir_ / "coco";
  const cv::Mat img1 = test_image(12, 10, 1), img2 = test_image(8, 6, 2),
                img3 = test_image(8, 6, 3);
  write_rgb(co / "images" / "one.png", img1);
  write_rgb(co / "images" / "two.png", img2);
  write_rgb(co / "images" / "three.png", img3);
  json j = {{"images",
             {{{"id", 1}, {"file_name", "one.png"}, {"width", 12}, {"height", 10}},
              {{"id", 2}, {"file_name", "two.png"}, {"width", 8}, {"height", 6}},
              {{"id", 7}, {"file_name", "three.png"}, {"width", 8}, {"height", 6}}}},
            {"categories",
             {{{"id", 1}, {"name", "grasper"}},
              {{"id", 2}, {"name", "hook"}},
              {{"id", 3}, {"name", "liver"}}}},
            {"annotations",
             {// grasper polygon: pixels 1..4 x 2..6
              {{"id", 1},
               {"image_id", 1},
               {"category_id", 1},
               {"iscrowd", 0},
               {"segmentation", {{1, 2, 5, 2, 5, 7, 1, 7}}}},
              // hook, uncompressed RLE over 10x12 column-major: 95 bg, 3 fg (column 9, rows 5..7)
              {{"id", 2},
               {"image_id", 1},
               {"category_id", 2},
               {"iscrowd", 1},
               {"segmentation", {{"counts", {95, 3, 22}}, {"size", {10, 12}}}}},
              // liver polygon on image 1: excluded by the label filter
              {{"id", 3},
               {"image_id", 1},
               {"category_id", 3},
               {"iscrowd", 0},
               {"segmentation", {{6, 0, 12, 0, 12, 4}}}},
              // hook, compressed RLE of counts [0, 40, 3, 5] on the 6x8 image (hand-made string)
              {{"id", 4},
               {"image_id", 2},
               {"category_id", 2},
               {"iscrowd", 1},
               {"segmentation", {{"counts", "0X13mN"}, {"size", {6, 8}}}}}}}};
  write_text(co / "instances.json", j.dump());
  cv::Mat f1 = cv::Mat::zeros(10, 12, CV_8UC1), f2 = cv::Mat::zeros(6, 8, CV_8UC1);
  f1(cv::Rect(1, 2, 4, 5)).setTo(1);
  f1(cv::Rect(9, 5, 1, 3)).setTo(1);
  f2(cv::Rect(0, 0, 6, 6)).setTo(1);
  f2(cv::Rect(6, 0, 1, 4)).setTo(1);
  f2(cv::Rect(7, 1, 1, 5)).setTo(1);
  const std::string base = "--format coco --input " + (co / "instances.json").string() +
                           " --images " + (co / "images").string();
  expect_import(
      base + " --labels grasper,hook", "out",
      {{"one", {f1, img1}}, {"two", {f2, img2}}, {"three", {cv::Mat::zeros(6, 8, CV_8UC1), img3}}},
      "3 images (2 with instrument)");

  auto with = [&](const std::function<void(json&)>& edit) {
    json bad = j;
    edit(bad);
    write_text(co / "bad.json", bad.dump());
    return "--format coco --input " + (co / "bad.json").string() + " --images " +
           (co / "images").string() + " --out " + p("x");
  };
  expect_error(with([](json& b) {
                 b["annotations"][1]["segmentation"]["counts"] = {95, 3, 21};
               }),
               "annotation 1 (image 1, 'hook'): RLE counts sum to 119, not h*w = 10*12 = 120");
  expect_error(with([](json& b) { b["annotations"][3]["segmentation"]["counts"] = "0X13m"; }),
               "annotation 3 (image 2, 'hook'): compressed RLE string ends inside a count");
  expect_error(with([](json& b) {
                 b["annotations"][3]["segmentation"]["size"] = {8, 6};
               }),
               "RLE size [8, 6] differs from the image's [6, 8]");
  expect_error(with([](json& b) { b["annotations"][0]["segmentation"][0][2] = 13; }),
               "annotation 0 (image 1, 'grasper'): polygon vertex (13, 2) outside the 12x10 image");
  // (image 7 has no RLE, whose own size check would answer first)
  expect_error(with([](json& b) { b["images"][2]["width"] = 9; }),
               "image 7 ('three.png'): annotated size 9x6 differs from image size 8x6");
  expect_error(with([](json& b) { b["annotations"][0]["image_id"] = 5; }),
               "annotation 0: image_id 5 is no image");
  expect_error(with([](json& b) { b["images"][1]["file_name"] = "missing.png"; }),
               "missing.png does not exist");
  expect_error(with([](json& b) { b.erase("categories"); }), "missing field 'categories'");
  expect_error(base + " --labels Grasper,scalpel,clip --out " + p("x"),
               "unknown labels 'scalpel', 'clip'; available: grasper, hook, liver");
  expect_refused("coco", (co / "none.json").string(), "none.json: annotation file does not exist");
  expect_refused("yolo", (co / "instances.json").string(),
                 "--format must be endovis17|endovis18|cholecseg8k|labelme|cvat|coco, got 'yolo'");
  // An existing set is never overwritten.
  expect_error(base + " --out " + p("out"), "already holds a segmentation set");
}

TEST_F(ImportSegmentation, ListLabelsPrintsClassesAndWritesNothing) {
  write_text(dir_ / "coco" / "i.json",
             R"({"images": [], "annotations": [],
                 "categories": [{"id": 1, "name": "grasper"}, {"id": 2, "name": "hook"}]})");
  ToolRun r = run("--format coco --input " + p("coco/i.json") + " --list-labels");
  EXPECT_NE(r.output.find("no image"), std::string::npos) << r.output;  // nothing to import
  write_text(dir_ / "labelme" / "a.json",
             R"({"imagePath": "a.png", "imageWidth": 4, "imageHeight": 4, "imageData": null,
                 "shapes": [{"label": "hook", "points": [[0, 0], [3, 0], [3, 3]]},
                            {"label": "grasper", "points": [[0, 0], [3, 0], [3, 3]]}]})");
  write_rgb(dir_ / "labelme" / "a.png", test_image(4, 4, 0));
  r = run("--format labelme --input " + p("labelme") + " --list-labels --labels nonesuch",
          Capture::kStdoutAndStderr);
  EXPECT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("classes of " + p("labelme") + " (labelme): grasper, hook"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir_ / "labelme" / "images"));
  // Paths in a config file are relative to its folder.
  write_text(dir_ / "labelme" / "import.yaml", "format: labelme\ninput: .\nout: ../from_config\n");
  r = run("--config " + p("labelme/import.yaml"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(lapfov::data::SegmentationFolder(p("from_config")).ids(),
            std::vector<std::string>{"a"});
}

// The shared real frames (a segmentation folder with binary instrument masks) written out in the
// CholecSeg8k layout (instrument = Grasper 31, the rest Liver 21) come back identical, in time
// order. Skips when the shared data folder is absent.
TEST_F(ImportSegmentation, RealFramesRoundTripThroughTheCholecSeg8kLayout) {
  const fs::path real = fs::path(LAPFOV_SHARED_DIR) / "data" / "real" / "cholecseg8k_video01";
  if (!fs::is_directory(real / "images")) GTEST_SKIP() << "no " << real << " (shared real data)";
  const lapfov::data::SegmentationFolder src(real.string());
  const fs::path clip = dir_ / "CholecSeg8k" / "video01" / "video01_00000";
  std::map<std::string, std::pair<cv::Mat, cv::Mat>> expected;
  for (size_t i = 0; i < src.size(); ++i) {
    const auto s = src.load(i);
    const std::string n = std::to_string(i);  // ids are video01_0000NN in time order
    ASSERT_EQ(s.id, "video01_" + std::string(6 - n.size(), '0') + n);
    write_rgb(clip / ("frame_" + n + "_endo.png"), s.image);
    cv::Mat ws(s.mask.size(), CV_8UC1, cv::Scalar(21)), ws3;
    ws.setTo(31, s.mask);
    cv::cvtColor(ws, ws3, cv::COLOR_GRAY2BGR);
    write_raw(clip / ("frame_" + n + "_endo_watershed_mask.png"), ws3);
    expected["video01_00000_frame_" + std::string(6 - n.size(), '0') + n] = {s.mask, s.image};
  }
  expect_import("--format cholecseg8k --input " + p("CholecSeg8k"), "out", expected,
                "20 images (19 with instrument)");
  // Name order is time order: the last five are frames 15..19, as in the source folder.
  const lapfov::data::SegmentationFolder back(p("out"));
  EXPECT_EQ(back.ids().back(), "video01_00000_frame_000019");
  EXPECT_EQ(back.ids()[back.size() - 5], "video01_00000_frame_000015");
}
