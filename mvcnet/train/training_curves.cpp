#include "mvcnet/train/training_curves.h"

#include "mvcnet/io/image_io.h"
#include "mvcnet/io/plot_curves.h"

namespace mvcnet::train {

void write_training_curves(const TrainingProgress& s, const std::string& path) {
  io::Curve loss{"loss", {}}, acc{"train pixel acc", {}}, vpix{"val pixel acc", {}},
      vcls{"val class acc", {}}, viou{"val mIoU", {}};
  for (size_t i = 0; i + 2 < s.train_curve.size(); i += 3) {
    loss.points.emplace_back(s.train_curve[i], s.train_curve[i + 1]);
    acc.points.emplace_back(s.train_curve[i], s.train_curve[i + 2]);
  }
  for (size_t i = 0; i + 3 < s.val_curve.size(); i += 4) {
    vpix.points.emplace_back(s.val_curve[i], s.val_curve[i + 1]);
    vcls.points.emplace_back(s.val_curve[i], s.val_curve[i + 2]);
    viou.points.emplace_back(s.val_curve[i], s.val_curve[i + 3]);
  }
  const cv::Mat img =
      io::plot_panels({{"training loss (deep supervision, sum over scales)", {loss}},
                       {"accuracy", {acc, vpix, vcls, viou}}},
                      "iteration");
  io::write_png(path, img);
}

}  // namespace mvcnet::train
