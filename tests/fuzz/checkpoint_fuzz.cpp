// Checkpoints and TorchScript exports (mvcnet/model): any bytes as a model file, read
// the ways the tools read them (the archive, the model in it, a predictor).
#include <stdexcept>

#include "fuzz_files.h"
#include "mvcnet/model/model_checkpoint.h"
#include "mvcnet/model/predictor.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace mvcnet;
  const std::string bytes((const char*)data, size);
  try {
    auto archive = model::open_archive_bytes("model.pt", bytes);
    model::read_model(archive, "model.pt");
  } catch (const std::exception&) {
  }
  const auto path = fuzz::write_file("model/model.pt", bytes);
  try {
    auto p = model::Predictor::load(path);
    const auto& info = p->info();
    if (info.width < 1 || info.height < 1 || info.options.num_classes < 1)
      fuzz::finding("a model was accepted with an impossible input size or class count");
  } catch (const std::exception&) {
  }
  return 0;
}
