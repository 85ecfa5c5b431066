#include "pipeline/perception/detector_factory.h"

#include <filesystem>
#include <sstream>

#include "pipeline/core/check.h"

namespace pb {

std::vector<std::string> DetectorNames() { return {"box_file", "histogram", "truth_box"}; }

std::unique_ptr<Detector> MakeDetector(const std::string& name, const DetectorOptions& options) {
  if (name == "truth_box") {
    if (options.instance_ids.empty())
      throw InputError("detector 'truth_box': no target instance ids given (the simulator "
                       "provides them; a real camera cannot use this detector)");
    return std::make_unique<TruthBoxDetector>(options.instance_ids, options.truth_box);
  }
  if (name == "histogram") {
    if (options.histogram_models)
      return std::make_unique<HistogramDetector>(*options.histogram_models, options.histogram);
    if (options.histogram_model.empty())
      throw InputError("detector 'histogram': no model file given (train one first)");
    return std::make_unique<HistogramDetector>(
        HistogramDetectorModel::Load(options.histogram_model), options.histogram);
  }
  if (name == "box_file") {
    if (options.box_file.empty())
      throw InputError("detector 'box_file': no box file given (--box-file FILE)");
    return std::make_unique<BoxFileDetector>(options.box_file);
  }
  std::ostringstream os;
  os << "unknown detector '" << name << "' (known:";
  for (const auto& n : DetectorNames()) os << " " << n;
  os << ")";
  throw InputError(os.str());
}

}  // namespace pb
