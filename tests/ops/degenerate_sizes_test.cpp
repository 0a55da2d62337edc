// Degenerate sizes on every path (AVX2, portable, composite): sources of 0 and 1 rows
// or columns, empty batches, huge pooling factors and out-of-range view indices. The
// sources lie against a protected page, so a read past their end is a crash here, not
// a silent read of a neighbour's memory (issue 14: the portable warp read past a
// height-1 plane, and segfaulted on a height-0 one).
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <torch/torch.h>
#include <unistd.h>

#include <limits>

#include "every_path.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

namespace ops = mvcnet::ops;

// A copy of `t` whose last byte is followed by an unreadable page.
class Guarded {
 public:
  explicit Guarded(const torch::Tensor& t) {
    const size_t page = size_t(::sysconf(_SC_PAGESIZE));
    const size_t bytes = size_t(t.numel()) * t.element_size();
    pages_ = (bytes + page - 1) / page + 1;
    base_ =
        ::mmap(nullptr, pages_ * page, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    EXPECT_NE(base_, MAP_FAILED);
    char* guard = static_cast<char*>(base_) + (pages_ - 1) * page;
    EXPECT_EQ(::mprotect(guard, page, PROT_NONE), 0);
    tensor = torch::from_blob(guard - bytes, t.sizes(), t.options());
    tensor.copy_(t);
    size_ = pages_ * page;
  }
  ~Guarded() { ::munmap(base_, size_); }
  torch::Tensor tensor;

 private:
  void* base_ = nullptr;
  size_t pages_ = 0, size_ = 0;
};

TEST(DegenerateSizes, WarpBilinearOnSourcesOfZeroAndOneRowsOrColumns) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  for (const auto dtype : {torch::kFloat, torch::kDouble})
    for (const auto& [Hs, Ws] : std::vector<std::pair<int64_t, int64_t>>{
             {0, 5}, {5, 0}, {1, 5}, {5, 1}, {1, 1}, {2, 1}, {1, 2}}) {
      SCOPED_TRACE(std::to_string(Hs) + "x" + std::to_string(Ws));
      torch::manual_seed(Hs * 10 + Ws);
      const auto src = torch::rand({1, 3, Hs, Ws}, dtype);
      const auto grid = torch::rand({1, 4, 4, 2}, dtype) * 2.4 - 1.2;
      const auto valid = torch::ones({1, 4, 4}, torch::kBool);
      // grid_sampler_2d is the definition; on an empty source every sample is 0.
      const auto expected = src.numel() ? at::grid_sampler_2d(src, grid, 0, 0, true)
                                        : torch::zeros({1, 3, 4, 4}, dtype);
      on_every_path([&] {
        Guarded s(src);
        const auto out = ops::warp_bilinear(s.tensor.requires_grad_(), grid, valid);
        EXPECT_TRUE(torch::allclose(out, expected, 1e-5, 1e-6));
        const auto g = torch::autograd::grad({out.sum()}, {s.tensor})[0];
        EXPECT_EQ(g.sizes(), src.sizes());
        EXPECT_TRUE(torch::isfinite(g).all().item<bool>());
      });
    }
}

TEST(DegenerateSizes, PoolingFactorsBeyondAnySizeGiveOneCell) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  const int64_t huge = std::numeric_limits<int64_t>::max();
  const auto grid = torch::rand({1, 3, 5, 2}) * 2 - 1;
  const auto valid = torch::ones({1, 3, 5}, torch::kBool);
  const auto labels = torch::randint(0, 4, {1, 3, 5}, torch::kLong);
  on_every_path([&] {
    const auto [coarse, coarse_valid] = ops::pool_grid(grid, valid, huge);
    EXPECT_EQ(coarse.sizes(), (std::vector<int64_t>{1, 1, 1, 2}));
    EXPECT_TRUE(torch::allclose(coarse.view({2}), grid.view({-1, 2}).mean(0)));
    EXPECT_EQ(ops::stochastic_label_pool(labels, huge, 0, 1).sizes(),
              (std::vector<int64_t>{1, 1, 1}));
    EXPECT_EQ(ops::stochastic_label_pool(labels.slice(1, 0, 0), huge, 0, 1).sizes(),
              (std::vector<int64_t>{1, 0, 1}));
  });
}

TEST(DegenerateSizes, ViewIndicesOutOfRangeAreRefused) {
  MVCNET_SKIP_UNDER_COMPOSITE_SWITCH();
  const auto grad = torch::ones({1, 1, 1, 8});
  for (const int64_t bad : {int64_t(2), int64_t(1) << 32, int64_t(-2)})
    on_every_path([&] {
      try {
        c10::Dispatcher::singleton()
            .findSchemaOrThrow("mvcnet::_view_max_pool_backward", "")
            .typed<at::Tensor(const at::Tensor&, const at::Tensor&, int64_t)>()
            .call(grad, torch::full({1, 1, 1, 8}, bad, torch::kLong), 2);
        ADD_FAILURE() << "accepted view index " << bad;
      } catch (const c10::Error& e) {
        EXPECT_NE(std::string(e.what()).find("'view_index' must lie in [-1, 2)"), std::string::npos)
            << e.what();
      }
    });
}

}  // namespace
}  // namespace mvcnet::test
