#include "detect/onnx_detector.hpp"

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/error.hpp"
#include "detect/detector.hpp"

namespace lidvel::detect {

namespace {

const char* const kCoco[] = {
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
    "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard",
    "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase",
    "scissors", "teddy bear", "hair drier", "toothbrush"};

std::string ShapeText(const cv::Mat& m) {
  std::string s = "[";
  for (int i = 0; i < m.dims; ++i) s += (i ? ", " : "") + std::to_string(m.size[i]);
  return s + "]";
}

}  // namespace

std::vector<std::string> ParseClassNames(const std::string& spec) {
  if (spec == "coco") return {std::begin(kCoco), std::end(kCoco)};
  std::vector<std::string> out;
  std::stringstream ss(spec);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(item);
  return out;
}

Letterbox MakeLetterbox(int iw, int ih, int nw, int nh) {
  const double s = std::min(static_cast<double>(nw) / iw, static_cast<double>(nh) / ih);
  const int rw = static_cast<int>(std::lround(iw * s)), rh = static_cast<int>(std::lround(ih * s));
  Letterbox lb;
  lb.scale_x = static_cast<double>(rw) / iw;
  lb.scale_y = static_cast<double>(rh) / ih;
  lb.pad_x = (nw - rw) / 2;
  lb.pad_y = (nh - rh) / 2;
  return lb;
}

cv::Mat LetterboxImage(const cv::Mat& image, const Letterbox& lb, int nw, int nh) {
  cv::Mat out(nh, nw, image.type(), cv::Scalar::all(114));
  const int rw = static_cast<int>(std::lround(image.cols * lb.scale_x)), rh = static_cast<int>(std::lround(image.rows * lb.scale_y));
  cv::Mat resized;
  cv::resize(image, resized, cv::Size(rw, rh), 0, 0, cv::INTER_LINEAR);
  resized.copyTo(out(cv::Rect(static_cast<int>(lb.pad_x), static_cast<int>(lb.pad_y), rw, rh)));
  return out;
}

std::vector<Box2D> DecodeYolo(const cv::Mat& out, const Letterbox& lb, int iw, int ih, const OnnxOptions& o,
                              const std::vector<std::string>& names) {
  if (out.dims != 3 || out.size[0] != 1 || out.type() != CV_32F)
    throw std::invalid_argument(fmt::format("ONNX output has shape {}; expected a float [1, N, 5 + C] (YOLOv5) or [1, 4 + C, N] (YOLOv8)", ShapeText(out)));
  std::string layout = o.layout;
  const int a = out.size[1], b = out.size[2];
  if (layout == "auto") layout = a < b ? "yolov8" : "yolov5";
  const int n = layout == "yolov8" ? b : a;        // candidates
  const int k = layout == "yolov8" ? a : b;        // values per candidate
  const int first_class = layout == "yolov8" ? 4 : 5;
  const int classes = k - first_class;
  if (classes < 1)
    throw std::invalid_argument(fmt::format("ONNX output has shape {}: too few values per candidate for the {} layout", ShapeText(out), layout));
  const float* data = out.ptr<float>();
  auto at = [&](int cand, int j) { return layout == "yolov8" ? data[j * n + cand] : data[cand * k + j]; };
  std::vector<cv::Rect2d> rects;
  std::vector<float> scores;
  std::vector<int> cls_of;
  for (int c = 0; c < n; ++c) {
    int best = 0;
    float best_s = -1;
    for (int j = 0; j < classes; ++j)
      if (at(c, first_class + j) > best_s) best_s = at(c, first_class + j), best = j;
    const double score = layout == "yolov8" ? best_s : best_s * at(c, 4);
    if (!(score >= o.score_threshold)) continue;
    const double cx = (at(c, 0) - lb.pad_x) / lb.scale_x, cy = (at(c, 1) - lb.pad_y) / lb.scale_y;
    const double w = at(c, 2) / lb.scale_x, h = at(c, 3) / lb.scale_y;
    rects.emplace_back(cx - 0.5 * w, cy - 0.5 * h, w, h);
    scores.push_back(static_cast<float>(score));
    cls_of.push_back(best);
  }
  // Suppression within each class: a pedestrian in front of a car keeps its own box.
  std::vector<int> keep;
  for (int cls : std::set<int>(cls_of.begin(), cls_of.end())) {
    std::vector<cv::Rect2d> r;
    std::vector<float> s;
    std::vector<int> back, kept;
    for (size_t i = 0; i < rects.size(); ++i)
      if (cls_of[i] == cls) r.push_back(rects[i]), s.push_back(scores[i]), back.push_back(static_cast<int>(i));
    cv::dnn::NMSBoxes(r, s, static_cast<float>(o.score_threshold), static_cast<float>(o.nms_iou), kept);
    for (int i : kept) keep.push_back(back[static_cast<size_t>(i)]);
  }
  std::sort(keep.begin(), keep.end(), [&](int x, int y) { return scores[x] != scores[y] ? scores[x] > scores[y] : x < y; });
  std::vector<Box2D> boxes;
  for (int i : keep) {
    Box2D bx;
    bx.x1 = std::clamp(rects[i].x, 0.0, static_cast<double>(iw));
    bx.y1 = std::clamp(rects[i].y, 0.0, static_cast<double>(ih));
    bx.x2 = std::clamp(rects[i].x + rects[i].width, 0.0, static_cast<double>(iw));
    bx.y2 = std::clamp(rects[i].y + rects[i].height, 0.0, static_cast<double>(ih));
    if (bx.x2 <= bx.x1 || bx.y2 <= bx.y1) continue;
    bx.cls = cls_of[i] < static_cast<int>(names.size()) ? CanonicalClass(names[cls_of[i]]) : "class" + std::to_string(cls_of[i]);
    bx.score = scores[i];
    boxes.push_back(bx);
  }
  return boxes;
}

OnnxDetector2D::OnnxDetector2D(OnnxOptions options, const std::vector<unsigned char>& model_onnx)
    : options_(std::move(options)), names_(ParseClassNames(options_.class_names)) {
  if (model_onnx.empty()) throw InputError(options_.model, "", "onnx.model", "the model file is empty");
  try {
    net_ = cv::dnn::readNetFromONNX(model_onnx);
  } catch (const cv::Exception& e) {
    throw InputError(options_.model, "", "onnx.model", std::string("not a loadable ONNX model: ") + e.what());
  }
  if (net_.empty()) throw InputError(options_.model, "", "onnx.model", "not a loadable ONNX model");
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
}

std::vector<Box2D> OnnxDetector2D::DetectImage(const cv::Mat& bgr) {
  const Letterbox lb = MakeLetterbox(bgr.cols, bgr.rows, options_.input_width, options_.input_height);
  cv::Mat in = bgr;
  if (in.channels() == 1) cv::cvtColor(bgr, in, cv::COLOR_GRAY2BGR);
  const cv::Mat boxed = LetterboxImage(in, lb, options_.input_width, options_.input_height);
  const cv::Mat blob = cv::dnn::blobFromImage(boxed, 1.0 / 255.0, cv::Size(), cv::Scalar(), /*swapRB=*/true, false);
  net_.setInput(blob);
  cv::Mat out;
  try {
    out = net_.forward();
  } catch (const cv::Exception& e) {
    throw InputError(options_.model, "", "onnx.model", std::string("the network failed to run: ") + e.what());
  }
  try {
    return DecodeYolo(out, lb, bgr.cols, bgr.rows, options_, names_);
  } catch (const std::invalid_argument& e) {
    throw InputError(options_.model, "", "output", e.what());
  }
}

std::vector<Box2D> OnnxDetector2D::Detect(const FrameContext& frame) {
  if (!frame.image || frame.image->empty()) return {};
  return DetectImage(*frame.image);
}

}  // namespace lidvel::detect
