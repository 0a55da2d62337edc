#include <gtest/gtest.h>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "../common/synthetic_world.h"
#include "mvcnet/data/augmentation.h"
#include "mvcnet/data/batch_loader.h"
#include "mvcnet/data/image_tensor.h"
#include "mvcnet/io/image_io.h"
#include "mvcnet/model/mvcnet.h"
#include "mvcnet_ops/ops.h"

namespace mvcnet::test {
namespace {

namespace fs = std::filesystem;

// A small synthetic dataset with exact depth.
const fs::path& dataset_dir() {
  auto o = world_options(2, 60, 160, 120, /*seed=*/11);
  o.keyframe_every = 15;
  o.radius = 12;
  o.sensor.depth_noise = o.sensor.depth_holes = false;
  return synthetic_world("pipeline_test", o);
}

data::SequenceDataset make_dataset(int64_t W, int64_t H) {
  return data::SequenceDataset(data::SequenceDataset::find_sequence_files({dataset_dir().string()}),
                               W, H);
}

TEST(DataPipeline, ResizedMultiViewBatchesKeepTheGeometry) {
  auto ds = make_dataset(80, 60);
  ASSERT_EQ(ds.size(), 8);
  data::FrameSampler sampler(ds, {2, 3, 10, 10, 5, 1});
  auto batch = data::assemble_batch(ds, sampler.plan(0, 0), {}, 0);
  batch.validate();
  EXPECT_EQ(batch.frame_rgb.sizes(), torch::IntArrayRef({2, 3, 3, 60, 80}));
  EXPECT_NEAR(batch.key_K[0][0][0].item<double>(), 0.82 * 160 / 2, 1e-4);
  EXPECT_NEAR(batch.key_K[0][0][2].item<double>(), (79.5 + 0.5) / 2 - 0.5, 1e-4);
  // The frames' labels, rendered by the synthetic world, warped into the keyframe with
  // the batch's depth and poses, agree with the keyframe's labels.
  const int64_t S = 2, F = 3, H = 60, W = 80;
  auto grids = model::keyframe_grids(batch, 0.03);
  auto plan = sampler.plan(0, 0);
  double agree = 0, valid = 0;
  for (int64_t s = 0; s < S; ++s)
    for (int64_t f = 0; f < F; ++f) {
      const auto& seq = ds.sequence(plan.items[s].sequence);
      const auto& fr = seq.frames[plan.items[s].frames[f]];
      auto label_path = seq.path("label/" + fs::path(fr.rgb).filename().string());
      auto labels =
          data::label_tensor(data::resize_nearest(io::read_labels(label_path), int(W), int(H)));
      auto onehot = torch::one_hot(labels, 14).permute({2, 0, 1}).unsqueeze(0).to(torch::kFloat);
      auto g = grids.grid.back()[s * F + f].unsqueeze(0);
      auto vm = grids.valid.back()[s * F + f].unsqueeze(0);
      auto warped = ops::warp_bilinear(onehot, g, vm).argmax(1)[0];
      agree += (warped == batch.key_labels[s]).logical_and(vm[0]).sum().item<double>();
      valid += vm.sum().item<double>();
    }
  EXPECT_GT(valid, 0.3 * S * F * H * W);
  EXPECT_GT(agree / valid, 0.93) << "agreement " << agree / valid;
}

TEST(DataPipeline, SamplerShufflesAndGrowsTheFramePool) {
  auto ds = make_dataset(40, 30);
  data::SamplerOptions o{2, 2, 4, 6, 5, 3};
  data::FrameSampler sampler(ds, o);
  EXPECT_EQ(sampler.batches_per_epoch(), 4);
  EXPECT_EQ(sampler.pool_size(0), 4);
  EXPECT_EQ(sampler.pool_size(4), 4);
  EXPECT_EQ(sampler.pool_size(5), 10);
  EXPECT_EQ(sampler.pool_size(12), 16);
  auto max_offset = [&](int64_t epoch) {
    int worst = 0;
    for (int64_t b = 0; b < sampler.batches_per_epoch(); ++b)
      for (const auto& item : sampler.plan(epoch, b).items)
        for (int64_t j : item.frames)
          worst = std::max(worst, std::abs(ds.sequence(item.sequence).frames[j].offset));
    return worst;
  };
  EXPECT_LE(max_offset(0), 2);   // the 4 nearest frames are offsets -2..2
  EXPECT_GT(max_offset(10), 2);  // later epochs reach further
  for (int64_t epoch : {0, 1}) {
    std::set<int64_t> seen;
    for (int64_t b = 0; b < 4; ++b)
      for (const auto& item : sampler.plan(epoch, b).items) {
        EXPECT_TRUE(seen.insert(item.sequence).second) << "a sequence twice in one epoch";
        EXPECT_NE(item.frames[0], item.frames[1]);
      }
    EXPECT_EQ(seen.size(), 8u);
  }
  std::vector<int64_t> e0, e1;
  for (int64_t b = 0; b < 4; ++b)
    e0.push_back(sampler.plan(0, b).items[0].sequence),
        e1.push_back(sampler.plan(1, b).items[0].sequence);
  EXPECT_NE(e0, e1);  // reshuffled every epoch
  data::FrameSampler again(ds, o);
  EXPECT_EQ(again.plan(3, 2).items[1].frames, sampler.plan(3, 2).items[1].frames);
  EXPECT_THROW(data::FrameSampler(ds, {9, 2, 4, 6, 5, 3}), std::invalid_argument);
  EXPECT_THROW(data::FrameSampler(ds, {2, 99, 4, 6, 5, 3}), std::invalid_argument);
}

TEST(DataPipeline, LoaderOrderIsIndependentOfWorkersAndResumes) {
  auto ds = make_dataset(40, 30);
  data::FrameSampler sampler(ds, {2, 2, 10, 10, 5, 7});
  std::vector<data::MultiViewBatch> one, three;
  {
    data::BatchLoader loader(ds, sampler, {1, 2, false, {}, 0});
    for (int i = 0; i < 6; ++i) one.push_back(loader.next());
    EXPECT_EQ(loader.epoch(), 1);
    EXPECT_EQ(loader.batch(), 2);
  }
  {
    data::BatchLoader loader(ds, sampler, {3, 4, false, {}, 0});
    for (int i = 0; i < 6; ++i) three.push_back(loader.next());
  }
  for (int i = 0; i < 6; ++i) {
    EXPECT_TRUE(torch::equal(one[i].frame_rgb, three[i].frame_rgb)) << i;
    EXPECT_TRUE(torch::equal(one[i].T_frame_key, three[i].T_frame_key)) << i;
  }
  data::BatchLoader resumed(ds, sampler, {2, 2, false, {}, 0}, 1, 1);
  EXPECT_TRUE(torch::equal(resumed.next().key_rgb, one[5].key_rgb));
}

TEST(DataPipeline, RankSharesOfABatchAreDisjointAndTheirUnionIsTheBatch) {
  auto ds = make_dataset(40, 30);
  data::FrameSampler sampler(ds, {4, 0, 10, 10, 5, 7});
  data::LoaderOptions lo{1, 2, /*augment=*/true, {}, 3};
  data::BatchLoader whole(ds, sampler, lo);
  data::BatchLoader first(ds, sampler, lo, 0, 0, 0, 2), second(ds, sampler, lo, 0, 0, 1, 2);
  ASSERT_GE(sampler.batches_per_epoch(), 2);
  for (int i = 0; i < sampler.batches_per_epoch(); ++i) {
    const auto plan = sampler.plan(0, i);
    const auto a = data::share_of(plan, 0, 2), b = data::share_of(plan, 1, 2);
    ASSERT_EQ(a.items.size(), 2u);
    EXPECT_EQ(a.first_item, 0);
    EXPECT_EQ(b.first_item, 2);
    EXPECT_EQ(a.items[1].sequence, plan.items[1].sequence);
    EXPECT_EQ(b.items[0].sequence, plan.items[2].sequence);
    // The shares' batches (augmented, with each item's own seed) are the whole batch's.
    const auto w = whole.next(), f = first.next(), s = second.next();
    EXPECT_TRUE(torch::equal(torch::cat({f.key_rgb, s.key_rgb}), w.key_rgb)) << i;
    EXPECT_TRUE(torch::equal(torch::cat({f.key_labels, s.key_labels}), w.key_labels)) << i;
    EXPECT_EQ(s.first_sequence, 2);
  }
  try {
    data::share_of(sampler.plan(0, 0), 0, 3);
    ADD_FAILURE() << "4 sequences split over 3 processes";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("a batch of 4 sequences cannot be split evenly over 3"),
              std::string::npos);
  }
  EXPECT_THROW(data::BatchLoader(ds, sampler, lo, 0, 0, 0, 3), std::invalid_argument);
}

TEST(DataPipeline, LoaderErrorsNameTheFile) {
  const fs::path copy = fs::temp_directory_path() / "mvcnet_pipeline_broken";
  fs::remove_all(copy);
  fs::copy(dataset_dir(), copy, fs::copy_options::recursive);
  data::SequenceDataset ds(data::SequenceDataset::find_sequence_files({copy.string()}), 40, 30);
  // Break one keyframe image after the sequence files were read.
  const auto bad = ds.sequence(0).path(ds.sequence(0).keyframe_rgb);
  std::ofstream(bad) << "not a png";
  data::FrameSampler sampler(ds, {8, 0, 10, 10, 5, 0});
  data::BatchLoader loader(ds, sampler, {2, 2, false, {}, 0});
  try {
    loader.next();
    ADD_FAILURE() << "a corrupt image was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(fs::path(bad).filename().string()), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("keyframe.rgb"), std::string::npos) << e.what();
  }
  fs::remove_all(copy);
}

TEST(DataPipeline, AugmentationTransformsColourDepthAndLabelsAlike) {
  const int64_t H = 48, W = 64;
  data::View v;
  v.labels = torch::randint(1, 14, {H / 8, W / 8}, torch::kLong)
                 .repeat_interleave(8, 0)
                 .repeat_interleave(8, 1);
  v.depth = v.labels.to(torch::kFloat).unsqueeze(0);  // depth = label: both nearest-resampled
  v.rgb = (v.labels.to(torch::kFloat) / 13.0).unsqueeze(0).repeat({3, 1, 1});
  v.K =
      torch::tensor({50.0, 0.0, 31.5, 0.0, 50.0, 23.5, 0.0, 0.0, 1.0}, torch::kFloat).view({3, 3});
  int mirrored = 0, padded = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    auto a = data::augment(v, {}, seed);
    ASSERT_EQ(a.rgb.sizes(), v.rgb.sizes());
    ASSERT_EQ(a.labels.sizes(), v.labels.sizes());
    EXPECT_TRUE(torch::equal(a.depth[0].to(torch::kLong), a.labels)) << seed;  // same transform
    auto labelled = a.labels > 0;
    padded += (~labelled).any().item<bool>();
    // Colour follows too (bicubic blurs edges: compare away from them, loosely).
    auto err = (a.rgb[0] - a.labels.to(torch::kFloat) / 13.0).abs().masked_select(labelled);
    EXPECT_LT(err.median().item<double>(), 0.02) << seed;
    // The same draw without the mirror: either identical or its mirror image.
    auto plain = data::augment(v, {0.8, 1.2, false}, seed);
    const bool flipped = !torch::equal(plain.labels, a.labels);
    if (flipped) {
      EXPECT_TRUE(torch::equal(plain.labels.flip({1}), a.labels)) << seed;
      EXPECT_NEAR(a.K[0][2].item<double>(), W - 1 - plain.K[0][2].item<double>(), 1e-4);
    }
    mirrored += flipped;
    const double fx =
        a.K[0][0].item<double>();  // scaled by the rounded size: 0.8 .. 1.2 within a pixel
    EXPECT_GE(fx, 0.79 * 50);
    EXPECT_LE(fx, 1.21 * 50);
  }
  EXPECT_GT(mirrored, 2);
  EXPECT_GT(padded, 2);  // scales below 1 pad with void
  EXPECT_TRUE(torch::equal(data::augment(v, {}, 3).labels, data::augment(v, {}, 3).labels));
}

}  // namespace
}  // namespace mvcnet::test
