// Parametric models of the Objectron categories (docs/categories.md).
//
// Each category is built from the primitives of scene_instance.h (or, for the
// shoe, a triangle mesh asset) with shape parameters drawn from ranges. The
// object frame is the Objectron cuboid frame (docs/reference.md#keypoint-order): +y up, +z front, +x
// completing a right-handed frame, the cuboid centre at the origin. The cuboid
// dims are never entered by hand: BuildCategoryObject places the parts, takes
// the union of their exact bounds (geometry.h) and translates the parts so that
// the centre of that union is the origin; ObjectInstance::dims is its size.
// The cuboid's bottom face (y = -dims.y/2) is where the object rests on its
// supporting plane.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "pipeline/core/annotation.h"
#include "pipeline/core/random.h"
#include "pipeline/core/types.h"
#include "sim/scene/scene_instance.h"

namespace cpsim::sim {

// A closed interval [lo, hi] sampled uniformly (lo == hi: a constant).
struct Range {
  double lo = 0.0;
  double hi = 0.0;
  double Sample(Rng& rng) const { return rng.Uniform(lo, hi); }
  double Mid() const { return 0.5 * (lo + hi); }
  bool Contains(double x) const { return x >= lo && x <= hi; }
  bool operator==(const Range&) const = default;
};

// How a part's material is drawn (sampler.h): kRandom uses the scene's
// `materials` options; the others are fixed styles with small random variation.
enum class MaterialStyle {
  kRandom,  // scene materials: random colour and a random texture type
  kLabel,   // random colour with a label texture (label bands or a label image)
  kDark,    // near-black glossy (tyres, lenses, screens, keyboards)
  kMetal,   // grey, specular (hubs, handlebars, laptop shell)
  kPaper,   // off-white matte (book pages)
  kFabric,  // random colour with the fabric image or noise texture
  kRubber,  // dark to mid grey matte (soles)
  kInside,  // dark matte (the visible inside of a cup or mug)
};
std::string MaterialStyleName(MaterialStyle style);

// One material slot of a category model; Primitive::material_index of a freshly
// built object indexes its category's slots.
struct MaterialSlot {
  std::string name;  // "body", "tyre", ...
  MaterialStyle style = MaterialStyle::kRandom;
};

// One shape parameter of a category model.
struct ShapeParamInfo {
  enum class Kind {
    kRange,        // a value drawn uniformly from a range
    kProbability,  // a probability p; the sampled value is 1 with probability p, else 0
  };
  std::string name;
  Kind kind = Kind::kRange;
  Range default_range;  // default sampled range (kProbability: lo = hi = p)
  double min = 0.0;     // hard limits of any range a scene file may set
  double max = 0.0;
  std::string unit;  // "m", "deg", "ratio", "probability"
  std::string doc;   // one line
};

struct CategoryInfo {
  std::string name;
  std::string summary;                 // one line: the model
  std::vector<ShapeParamInfo> params;  // in sampling order
  std::vector<MaterialSlot> material_slots;
  Symmetry symmetry;                            // evaluation symmetry and training rotations
  std::optional<Vec3> published_relative_dims;  // docs/reference.md#relative-dims example, if any
  std::string default_mesh;                     // mesh asset name (shoe), else empty

  const ShapeParamInfo* FindParam(const std::string& name) const;
};

// The 10 categories in a fixed order: bike, book, bottle, camera, cereal_box,
// chair, cup, mug, laptop, shoe.
const std::vector<std::string>& CategoryNames();
// nullptr if `name` is not a category.
const CategoryInfo* FindCategory(const std::string& name);
// Aborts (a bug) if `name` is not a category: callers validate names first.
const CategoryInfo& GetCategory(const std::string& name);

// Sampled shape parameter values by name (kProbability parameters: 0 or 1).
using ShapeValues = std::map<std::string, double>;
// Ranges per parameter name; parameters absent from the map use their defaults.
using ShapeRanges = std::map<std::string, Range>;

// Draws every parameter of the category, in table order, one Rng draw each
// (so the stream position never depends on the values).
ShapeValues SampleShape(const CategoryInfo& category, const ShapeRanges& ranges, Rng& rng);
// The midpoint of each default range (kProbability parameters: 0); for tests and docs.
ShapeValues DefaultShape(const CategoryInfo& category);

// A triangle-mesh asset with named parts (an OBJ's groups), in its own frame.
struct MeshAsset {
  std::string name;  // asset reference it was loaded from
  struct Part {
    std::string name;
    std::shared_ptr<const TriangleMesh> mesh;
  };
  std::vector<Part> parts;
};

// Why a category model was or was not built.
enum class BuildStatus {
  kNotRun,            // nothing built yet (a default-constructed result)
  kOk,                // `object` holds the model
  kUnknownCategory,   // not one of CategoryNames()
  kMissingParameter,  // a shape parameter of the category is missing or not finite
  kMissingMesh,       // a mesh-based category (shoe) without a mesh asset with parts
  kDegenerateMesh,    // the mesh asset has zero extent along an axis
  kDegenerateCuboid,  // the parts' bounds are not a finite box of positive size
};
// "not_run", "ok", "unknown_category", "missing_parameter", "missing_mesh",
// "degenerate_mesh", "degenerate_cuboid".
std::string BuildStatusName(BuildStatus status);

// Result of building a category model.
struct BuildResult {
  BuildStatus status = BuildStatus::kNotRun;
  // "ok", or one line saying why not (which parameter, which mesh).
  std::string message = "not run";
  ObjectInstance object;  // the model when ok()

  bool ok() const { return status == BuildStatus::kOk; }
  // One line: status, (when ok) category, number of parts and cuboid dims, message.
  std::string ToString() const;
};

// Builds one object of `category` from parameter values (every parameter of the
// category must be present; extra keys are ignored). `mesh` is required for
// categories with a default_mesh. The object comes back in its cuboid frame with
// parts, dims, symmetry, attributes ({"shape": values} plus the category's flags:
// laptop "hinge_angle_deg", book "pose", cup/mug "mug", chair "symmetric", shoe
// "mesh"), category, instance_id 1, is_target true and an identity world pose;
// Primitive::material_index indexes category.material_slots.
BuildResult BuildCategoryObject(const std::string& category, const ShapeValues& values,
                                const std::shared_ptr<const MeshAsset>& mesh = nullptr);

// Translates the parts so that the centre of their exact bounds is the origin and
// sets object->dims to the bounds' size (the exact cuboid). Used by the category
// models and for the plain-primitive distractors.
void CenterOnCuboid(ObjectInstance* object);

}  // namespace cpsim::sim
