// The building blocks of the annotation importers: COCO RLE (string and counts), polygon
// rasterisation in both pixel conventions, the XML reader, and the segmentation folder writer.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>
#include <utility>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/scratch.hpp"
#include "lapfov/data/errors.hpp"
#include "lapfov/data/segmentation_folder.hpp"
#include "lapfov/data/segmentation_import.hpp"
#include "lapfov/data/xml.hpp"

namespace fs = std::filesystem;
using namespace lapfov::data;

namespace {

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no error)";
}

// `f` throws a DataError whose message contains `part`.
template <class F>
void expect_error(F&& f, const std::string& part) {
  const std::string what = error_of(std::forward<F>(f));
  EXPECT_NE(what.find(part), std::string::npos) << what;
}

}  // namespace

// Worked by hand from pycocotools' rleToString: counts [0, 40, 3, 5].
//   0  -> '0';  40 = 0b01000|1<<5 -> chars (8|0x20)+48 = 'X', 1+48 = '1';  3 -> '3';
//   5 - 40 = -35: low 5 bits 29 with more (0x10 set, rest -2 != -1) -> (29|0x20)+48 = 'm',
//   then -2 & 31 = 30, rest -1 -> stop -> 30+48 = 'N'.
TEST(CocoRle, HandMadeStringDecodesToKnownCounts) {
  const std::vector<std::uint32_t> counts = {0, 40, 3, 5};
  EXPECT_EQ(coco_rle_decode_string("0X13mN", "t"), counts);
  EXPECT_EQ(coco_rle_encode_string(counts), "0X13mN");
  EXPECT_EQ(coco_rle_decode_string("1210", "t"), (std::vector<std::uint32_t>{1, 2, 1, 2}));
  // 6x8 column-major: 40 ones = columns 0..5 and rows 0..3 of column 6; then rows 4,5 of column 6
  // and row 0 of column 7 are 0; rows 1..5 of column 7 are 1.
  const cv::Mat m = coco_rle_to_mask(counts, 6, 8, "t");
  cv::Mat expect = cv::Mat::zeros(6, 8, CV_8UC1);
  expect(cv::Rect(0, 0, 6, 6)).setTo(1);
  expect(cv::Rect(6, 0, 1, 4)).setTo(1);
  expect(cv::Rect(7, 1, 1, 5)).setTo(1);
  EXPECT_EQ(cv::countNonZero(m != expect), 0);
}

TEST(CocoRle, EncodeDecodeRoundTripOnRandomMasks) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const int h = 1 + static_cast<int>(rng() % 40), w = 1 + static_cast<int>(rng() % 40);
    cv::Mat m(h, w, CV_8UC1);
    // Blobs and long runs (counts > 31 need several characters; deltas go negative).
    cv::randu(m, 0, 2);
    if (trial % 2) m(cv::Rect(0, 0, w, h / 2)).setTo(trial % 4 == 1 ? 1 : 0);
    const auto counts = coco_rle_from_mask(m);
    const std::string s = coco_rle_encode_string(counts);
    EXPECT_EQ(coco_rle_decode_string(s, "t"), counts);
    EXPECT_EQ(cv::countNonZero(coco_rle_to_mask(counts, h, w, "t") != m), 0);
  }
  // Large runs: 1e6 background pixels and a run after a longer one (negative delta).
  const std::vector<std::uint32_t> big = {1000000, 70000, 5, 3000000, 1};
  EXPECT_EQ(coco_rle_decode_string(coco_rle_encode_string(big), "t"), big);
}

TEST(CocoRle, RejectsBadRuns) {
  expect_error(
      [] {
        coco_rle_to_mask({1, 2, 3}, 2, 2, "a.json");
      },
      "a.json: RLE counts sum to 6, not h*w = 2*2 = 4");
  expect_error([] { coco_rle_decode_string("0X", "a"); }, "ends inside a count");
  expect_error([] { coco_rle_decode_string("1 2", "a"); }, "outside '0'..'o'");
}

TEST(FillPolygon, CornerOriginFillsPixelsWhoseCentreIsInside) {
  cv::Mat m = cv::Mat::zeros(10, 12, CV_8UC1);
  fill_polygon(m, {{2, 3}, {7, 3}, {7, 8}, {2, 8}}, PixelConvention::kCornerOrigin, "t");
  cv::Mat expect = cv::Mat::zeros(10, 12, CV_8UC1);
  expect(cv::Rect(2, 3, 5, 5)).setTo(1);  // area 25 = the polygon's area
  EXPECT_EQ(cv::countNonZero(m != expect), 0);
  // A right triangle (0,0)-(12,0)-(0,10): pixel (x,y) in iff (x+.5)/12 + (y+.5)/10 < 1.
  cv::Mat t = cv::Mat::zeros(10, 12, CV_8UC1);
  fill_polygon(t, {{0, 0}, {12, 0}, {0, 10}}, PixelConvention::kCornerOrigin, "t");
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x)
      EXPECT_EQ(t.at<uchar>(y, x), (x + 0.5) / 12 + (y + 0.5) / 10 < 1 ? 1 : 0) << x << "," << y;
  // The full image is a valid polygon.
  cv::Mat f = cv::Mat::zeros(10, 12, CV_8UC1);
  fill_polygon(f, {{0, 0}, {12, 0}, {12, 10}, {0, 10}}, PixelConvention::kCornerOrigin, "t");
  EXPECT_EQ(cv::countNonZero(f), 120);
}

TEST(FillPolygon, CentreOriginIncludesTheOutline) {
  cv::Mat m = cv::Mat::zeros(10, 12, CV_8UC1);
  fill_polygon(m, {{2, 3}, {7, 3}, {7, 8}, {2, 8}}, PixelConvention::kCentreOrigin, "t");
  cv::Mat expect = cv::Mat::zeros(10, 12, CV_8UC1);
  expect(cv::Rect(2, 3, 6, 6)).setTo(1);  // pixels 2..7 x 3..8, as LabelMe/PIL draw it
  EXPECT_EQ(cv::countNonZero(m != expect), 0);
  // Triangle (0,0)-(10,0)-(0,7): interior pixels are those with x/10 + y/7 <= 1 (centres on
  // integer coordinates), plus the drawn outline of the slanted edge.
  cv::Mat t = cv::Mat::zeros(10, 12, CV_8UC1), e = t.clone();
  fill_polygon(t, {{0, 0}, {10, 0}, {0, 7}}, PixelConvention::kCentreOrigin, "t");
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 12; ++x) e.at<uchar>(y, x) = 7 * x + 10 * y <= 70 ? 1 : 0;
  cv::line(e, {10, 0}, {0, 7}, cv::Scalar(1), 1, cv::LINE_8);
  EXPECT_EQ(cv::countNonZero(t != e), 0);
  EXPECT_GT(cv::countNonZero(t), 40);  // area 35 + the half-pixel band along the outline
}

TEST(FillPolygon, RejectsVerticesOutsideTheImageAndDegeneratePolygons) {
  cv::Mat m = cv::Mat::zeros(10, 12, CV_8UC1);
  expect_error(
      [&] {
        fill_polygon(m, {{0, 0}, {12.5, 0}, {0, 10}}, PixelConvention::kCornerOrigin, "s");
      },
      "s: polygon vertex (12.5, 0) outside the 12x10 image");
  expect_error(
      [&] {
        fill_polygon(m, {{0, 0}, {11.5, 0}, {0, 10}}, PixelConvention::kCentreOrigin, "s");
      },
      "polygon vertex (0, 10) outside");
  expect_error(
      [&] {
        fill_polygon(m, {{0, 0}, {1, 1}}, PixelConvention::kCornerOrigin, "s");
      },
      "2 vertices");
}

TEST(Xml, ParsesElementsAttributesEntitiesAndComments) {
  const XmlElement r = parse_xml(
      "<?xml version=\"1.0\" encoding=\"utf-8\"?>\n<!-- c -->\n<annotations>\n"
      "  <meta><task><labels><label><name>a &amp; b</name></label></labels></task></meta>\n"
      "  <image id='0' name=\"x.png\"><polygon label=\"t&lt;1\" points=\"1,2;3,4\"/></image>\n"
      "  <![CDATA[<raw>]]>\n</annotations>\n",
      "f.xml");
  EXPECT_EQ(r.name, "annotations");
  ASSERT_NE(r.find_path("meta/task/labels/label/name"), nullptr);
  EXPECT_EQ(r.find_path("meta/task/labels/label/name")->text, "a & b");
  const auto imgs = r.children_named("image");
  ASSERT_EQ(imgs.size(), 1u);
  EXPECT_EQ(imgs[0]->line, 5);
  EXPECT_EQ(imgs[0]->attr("name", "f"), "x.png");
  EXPECT_EQ(imgs[0]->children.at(0).attr("label", "f"), "t<1");
  EXPECT_NE(r.text.find("<raw>"), std::string::npos);
}

TEST(Xml, MalformedInputNamesTheLine) {
  struct Case {
    const char* xml;
    const char* error;
  };
  for (const Case& c :
       {Case{"<a>\n<b></a>", "f.xml:2: malformed XML: </a> closes <b> (line 2)"},
        Case{"<a>\n<b/>\n", "<a> (line 1) is not closed"}, Case{"<a x=1/>", "is not quoted"},
        Case{"<a>&nbsp;</a>", "unknown entity &nbsp;"}, Case{"<a/><b/>", "content after the root"},
        Case{"", "expected the root element"}})
    expect_error([&] { parse_xml(c.xml, "f.xml"); }, c.error);
}

TEST(SegmentationFolderWriter, WritesAReadableFolderAndRemovesItUnlessFinished) {
  const fs::path dir = lapfov::testing::process_temp_dir() / "lapfov_segw";
  fs::remove_all(dir);
  SegmentationSample s{"a", cv::Mat(4, 5, CV_8UC3, cv::Scalar(1, 2, 3)),
                       cv::Mat::zeros(4, 5, CV_8UC1)};
  s.mask.at<uchar>(1, 2) = 1;
  {
    SegmentationFolderWriter w(dir.string());
    w.write(s);
    expect_error([&] { w.write(s); }, "'a' written twice");
  }  // not finished: removed
  EXPECT_FALSE(fs::exists(dir / "images" / "a.png"));
  {
    SegmentationFolderWriter w(dir.string());
    w.write(s);
    w.finish();
  }
  const SegmentationSample back = SegmentationFolder(dir.string()).load(0);
  EXPECT_EQ(back.image.at<cv::Vec3b>(0, 0), cv::Vec3b(1, 2, 3));
  EXPECT_EQ(cv::countNonZero(back.mask != s.mask), 0);
  EXPECT_EQ(cv::imread((dir / "masks" / "a.png").string(), cv::IMREAD_UNCHANGED).at<uchar>(1, 2),
            255);
  expect_error([&] { SegmentationFolderWriter again(dir.string()); },
               "already holds a segmentation set");
  fs::remove_all(dir);
}
