#pragma once
// The `onnx` 2D detector (SPEC §5): a YOLO-style ONNX model run by OpenCV DNN. The image is
// letterboxed into the network input (aspect kept, grey padding), the output decoded in either of
// the two common layouts — YOLOv5 [1, N, 5 + C] (cx, cy, w, h, objectness, class scores) or YOLOv8
// [1, 4 + C, N] (cx, cy, w, h, class scores) — thresholded, suppressed per class (NMS) and mapped
// back to image pixels. No weights ship with lidvel: the user gives the model path, io/ reads it.
#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <string>
#include <vector>

#include "detect/detection2d.hpp"

namespace lidvel::detect {

struct OnnxOptions {
  std::string model;                  // path to the .onnx file (required for --detector onnx)
  int input_width = 640, input_height = 640;
  double score_threshold = 0.25;      // objectness × class score (v5) or class score (v8)
  double nms_iou = 0.45;
  std::string layout = "auto";        // auto | yolov5 | yolov8
  // Class names by output index, comma-separated; "coco" is the 80 COCO names.
  std::string class_names = "coco";
};

// How the image sits in the network input: input = image · scale + pad.
struct Letterbox {
  double scale_x = 1, scale_y = 1, pad_x = 0, pad_y = 0;
};
Letterbox MakeLetterbox(int image_width, int image_height, int input_width, int input_height);
cv::Mat LetterboxImage(const cv::Mat& image, const Letterbox& lb, int input_width, int input_height);

// The network output (3-D, batch 1) decoded into image-pixel boxes clipped to the image;
// std::invalid_argument naming the shape when it fits neither layout.
std::vector<Box2D> DecodeYolo(const cv::Mat& output, const Letterbox& lb, int image_width, int image_height,
                              const OnnxOptions& options, const std::vector<std::string>& class_names);

std::vector<std::string> ParseClassNames(const std::string& spec);

class OnnxDetector2D final : public Detector2D {
 public:
  // model_onnx: the bytes of the .onnx file named by options.model (read by io/, so this stage does
  // no file I/O). InputError naming the model file when they are not a loadable ONNX graph.
  OnnxDetector2D(OnnxOptions options, const std::vector<unsigned char>& model_onnx);
  std::vector<Box2D> Detect(const FrameContext& frame) override;
  std::vector<Box2D> DetectImage(const cv::Mat& bgr);
  std::string name() const override { return "onnx"; }

 private:
  OnnxOptions options_;
  std::vector<std::string> names_;
  cv::dnn::Net net_;
};

}  // namespace lidvel::detect
