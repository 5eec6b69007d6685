#pragma once
/// @file
/// Off-policy data transformations applied as experiences are replayed
/// (§2.4.1, §3.4.2): learning from phantom targets ("phantom targets were
/// generated when experiences were replayed by modifying the position of the
/// target by a random distance") and data transformations such as mirroring
/// a symmetric plant. A transform rewrites a copy of the sampled experience;
/// the stored experience is never changed.

#include <memory>
#include <span>
#include <vector>

#include "wirefit/common/random.hpp"

namespace wirefit {

/// A replayed experience that a transform may rewrite. The reward is the raw
/// reward (the learner applies Eq 3.6 afterwards).
struct MutableExperience {
  std::span<double> state;
  std::span<double> action;
  std::span<double> next_state;  ///< meaningless when terminal
  double reward = 0.0;
  bool terminal = false;
};

/// Called on the thinking thread for every replay. Must be real-time safe in
/// the same sense as think: no allocation, no blocking, no throwing.
class ReplayTransform {
 public:
  virtual ~ReplayTransform() = default;
  /// Rewrite `experience` in place; `rng` is the learner's replay stream, so
  /// results stay reproducible from the learner's seed.
  virtual void apply(MutableExperience& experience, Rng& rng) const noexcept = 0;
};

/// The mirror image of a plant that is symmetric under negating every state
/// and action component (cart-pole, 1-D tracking); the reward is unchanged.
inline void negate_experience(MutableExperience& e) noexcept {
  for (double& v : e.state) v = -v;
  for (double& v : e.next_state) v = -v;
  for (double& v : e.action) v = -v;
}

/// A deterministic data transformation (a mirror image, §2.4.1) applied to a
/// replay with probability `probability`.
class RandomlyApplied final : public ReplayTransform {
 public:
  using Function = void (*)(MutableExperience&) noexcept;
  RandomlyApplied(Function function, double probability)
      : function_(function), probability_(probability) {}
  void apply(MutableExperience& experience, Rng& rng) const noexcept override {
    if (rng.uniform() < probability_) function_(experience);
  }

 private:
  Function function_;
  double probability_;
};

/// Several transforms, owned and applied in order.
class TransformChain final : public ReplayTransform {
 public:
  void add(std::unique_ptr<ReplayTransform> transform) { transforms_.push_back(std::move(transform)); }
  bool empty() const noexcept { return transforms_.empty(); }
  void apply(MutableExperience& experience, Rng& rng) const noexcept override {
    for (const auto& t : transforms_) t->apply(experience, rng);
  }

 private:
  std::vector<std::unique_ptr<ReplayTransform>> transforms_;
};

}  // namespace wirefit
