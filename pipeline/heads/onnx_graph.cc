#include "pipeline/heads/onnx_graph.h"

#include <fstream>
#include <set>

#include "onnx/onnx_pb.h"
#include "pipeline/core/error.h"
#include "pipeline/core/fs_util.h"
#include "pipeline/heads/letterbox.h"

namespace cpsim {

std::string OnnxDim::ToString() const {
  if (fixed()) return std::to_string(value);
  return param.empty() ? "?" : param;
}

std::string OnnxValueInfo::ShapeString() const {
  if (!has_shape) return "(no shape)";
  std::string s;
  for (size_t i = 0; i < dims.size(); ++i) s += (i ? "x" : "") + dims[i].ToString();
  return s.empty() ? "(a scalar)" : s;
}

std::string NetworkInputSize::ToString() const {
  return std::to_string(width) + "x" + std::to_string(height);
}

namespace {

// Names longer than this are cut in messages (a model is data).
constexpr size_t kMaxShownName = 100;

std::string Shown(const std::string& name) {
  return name.size() <= kMaxShownName ? name : name.substr(0, kMaxShownName) + "...";
}

OnnxValueInfo Info(const onnx::ValueInfoProto& v) {
  OnnxValueInfo out;
  out.name = v.name();
  if (v.has_type() && v.type().has_tensor_type() && v.type().tensor_type().has_shape()) {
    out.has_shape = true;
    for (const auto& d : v.type().tensor_type().shape().dim()) {
      OnnxDim dim;
      if (d.has_dim_value() && d.dim_value() > 0) {
        dim.value = d.dim_value();
      } else if (d.has_dim_param()) {
        dim.param = Shown(d.dim_param());
      }
      out.dims.push_back(std::move(dim));
    }
  }
  return out;
}

}  // namespace

OnnxGraphInfo ReadOnnxGraphInfo(const std::filesystem::path& model) {
  const std::string file = DisplayPath(model);
  CheckReadableFile(model, kMaxModelBytes, "expected an existing ONNX model file");
  std::ifstream in(model, std::ios::binary);
  if (!in) throw InputError(file, "", "expected an ONNX model file cpsim can open");
  // The protobuf parser bounds every length it reads by the bytes that remain
  // (and the whole message by 2 GiB): a truncated or garbage file fails here.
  onnx::ModelProto proto;
  if (!proto.ParseFromIstream(&in)) {
    throw InputError(
        file, "", "expected an ONNX model (the file is not a valid ONNX protobuf: truncated or not a model)");
  }
  if (!proto.has_graph()) throw InputError(file, "", "expected an ONNX model (the file holds no graph)");
  const onnx::GraphProto& graph = proto.graph();
  std::set<std::string> initializers;
  for (const auto& t : graph.initializer()) initializers.insert(t.name());
  for (const auto& t : graph.sparse_initializer()) initializers.insert(t.values().name());
  OnnxGraphInfo info;
  for (const auto& v : graph.input()) {
    if (initializers.count(v.name()) == 0) info.inputs.push_back(Info(v));
  }
  for (const auto& v : graph.output()) info.outputs.push_back(Info(v));
  if (info.inputs.empty())
    throw InputError(file, "graph inputs", "expected an ONNX model with an image input (the graph has none)");
  return info;
}

std::optional<NetworkInputSize> DeclaredInputSize(const OnnxGraphInfo& graph,
                                                  const std::filesystem::path& model) {
  const std::string file = DisplayPath(model);
  CPSIM_CHECK(!graph.inputs.empty(), "ReadOnnxGraphInfo guarantees an input");
  const OnnxValueInfo& in = graph.inputs.front();
  if (!in.has_shape) return std::nullopt;
  const std::string where = "input '" + Shown(in.name) + "'";
  const std::string got = " (it is declared " + in.ShapeString() + ")";
  if (in.dims.size() != 4) throw InputError(file, where, "expected an image batch of shape 1x3xHxW" + got);
  if (in.dims[0].fixed() && in.dims[0].value != 1) {
    throw InputError(file, where, "expected a batch of 1 image, 1x3xHxW" + got);
  }
  if (in.dims[1].fixed() && in.dims[1].value != 3) {
    throw InputError(file, where, "expected 3 colour channels, 1x3xHxW" + got);
  }
  if (!in.dims[2].fixed() || !in.dims[3].fixed()) return std::nullopt;
  for (const long long side : {in.dims[2].value, in.dims[3].value}) {
    if (side % kInputMultiple != 0 || side > kMaxInputSide) {
      throw InputError(file, where,
                       "expected an input height and width that are multiples of 32 up to " +
                           std::to_string(kMaxInputSide) + got);
    }
  }
  return NetworkInputSize{static_cast<int>(in.dims[3].value), static_cast<int>(in.dims[2].value)};
}

std::vector<std::string> OutputNames(const OnnxGraphInfo& graph) {
  std::vector<std::string> names;
  for (const auto& o : graph.outputs) names.push_back(o.name);
  return names;
}

NetworkInputSize ResolveOnnxInputSize(const std::filesystem::path& model,
                                      const std::optional<NetworkInputSize>& given,
                                      const std::string& option) {
  return ResolveOnnxInputSize(ReadOnnxGraphInfo(model), model, given, option);
}

NetworkInputSize ResolveOnnxInputSize(const OnnxGraphInfo& graph, const std::filesystem::path& model,
                                      const std::optional<NetworkInputSize>& given,
                                      const std::string& option) {
  const std::optional<NetworkInputSize> declared = DeclaredInputSize(graph, model);
  const std::string file = DisplayPath(model);
  const OnnxValueInfo& in = graph.inputs.front();
  const std::string input = "input '" + Shown(in.name) + "' " + in.ShapeString();
  if (declared) {
    if (given && !(*given == *declared)) {
      throw InputError(option, "",
                       "expected the input size that " + file + " declares, " + declared->ToString() +
                           " (WxH; its " + input + "), or no " + option + "; got " + given->ToString());
    }
    return *declared;
  }
  if (!given) {
    throw InputError(option, "",
                     "expected a network input size WxH for " + file + ", whose " + input +
                         " has a dynamic height or width");
  }
  return *given;
}

}  // namespace cpsim
