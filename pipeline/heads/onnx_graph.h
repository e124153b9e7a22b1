// The declared interface of an ONNX model: the names and shapes of its graph's
// inputs and outputs, read from the file with Debian's ONNX protobuf library
// (libonnx-dev: onnx::ModelProto, ModelProto.graph.input / .output ->
// ValueInfoProto.type.tensor_type.shape.dim, each a dim_value or a dim_param).
// OpenCV's dnn module does not expose a model's declared input shape, and runs
// a fully convolutional network at any input size without an error, so the
// network input size is taken from here (docs/heads.md, "ONNX models").
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace cpsim {

// One dimension of a declared shape: a fixed size (value > 0), or dynamic
// (value 0: a dim_param such as "H", or neither).
struct OnnxDim {
  long long value = 0;
  std::string param;

  bool fixed() const { return value > 0; }
  // "256", "H" (a named dynamic dimension) or "?" (an unnamed one).
  std::string ToString() const;
};

struct OnnxValueInfo {
  std::string name;
  bool has_shape = false;     // false: the type carries no shape at all
  std::vector<OnnxDim> dims;  // in order (N, C, H, W for an image input)

  // "1x3x256x192", "1x3xHxW"; "(no shape)" without one.
  std::string ShapeString() const;
};

struct OnnxGraphInfo {
  std::vector<OnnxValueInfo> inputs;   // the graph inputs that are not initializers, in order
  std::vector<OnnxValueInfo> outputs;  // the graph outputs, in order
};

// Reads the graph's declared inputs and outputs. Throws InputError naming the
// file for a missing, unreadable or oversized file (CheckReadableFile,
// kMaxModelBytes), a file that is not an ONNX model (protobuf parsing fails:
// truncated, garbage) and a graph without an input.
OnnxGraphInfo ReadOnnxGraphInfo(const std::filesystem::path& model);

// A network input size, pixels.
struct NetworkInputSize {
  int width = 0;
  int height = 0;
  bool operator==(const NetworkInputSize& o) const { return width == o.width && height == o.height; }
  std::string ToString() const;  // "192x256" (W x H)
};

// The input size the model declares for its image input (the first input),
// or nullopt when its height or width is dynamic (or it declares no shape).
// Throws InputError(model, "input '<name>'", ...) when the declared shape is
// not an image batch cpsim can feed: rank other than 4, a fixed batch other
// than 1, a fixed channel count other than 3, or fixed sides that are not
// positive multiples of 32 up to kMaxInputSide.
std::optional<NetworkInputSize> DeclaredInputSize(const OnnxGraphInfo& graph,
                                                  const std::filesystem::path& model);

// The network input size to run `model` at, given the size the user asked for
// (`given`, named `option` in messages; nullopt when the option was not given):
//  - the model declares a fixed H and W: that size; `given` must equal it,
//    otherwise InputError(option, "", ...) naming the model file and both sizes;
//  - the model's H or W is dynamic: `given`, which is then required
//    (InputError(option, "", ...) naming the model file without it).
NetworkInputSize ResolveOnnxInputSize(const std::filesystem::path& model,
                                      const std::optional<NetworkInputSize>& given,
                                      const std::string& option = "--input-size");
// The same with the graph already read (ReadOnnxGraphInfo(model)).
NetworkInputSize ResolveOnnxInputSize(const OnnxGraphInfo& graph, const std::filesystem::path& model,
                                      const std::optional<NetworkInputSize>& given,
                                      const std::string& option = "--input-size");
// The names of the graph's outputs, in order.
std::vector<std::string> OutputNames(const OnnxGraphInfo& graph);

}  // namespace cpsim
