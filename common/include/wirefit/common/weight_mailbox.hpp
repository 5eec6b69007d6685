#pragma once
/// @file
/// Wait-free handoff of network weights from a writer (think thread, network
/// receiver) to one real-time reader (the act thread): a triple buffer. The
/// writer fills its back buffer and swaps it with the middle one; the reader
/// swaps the middle one in only when it is fresh. Neither side ever waits,
/// and the reader always sees one complete set of weights, never a mix.

#include <array>
#include <atomic>
#include <cstdint>
#include <span>

#include "wirefit/common/network.hpp"

namespace wirefit {

class WeightMailbox {
 public:
  /// All three buffers start as copies of `initial`.
  explicit WeightMailbox(const Network& initial) : buffers_{initial, initial, initial} {}

  // ---- writer side (one thread) -----------------------------------------
  /// The buffer to fill before `publish`. Writer-owned until then.
  Network& back() noexcept { return buffers_[back_]; }
  /// Hand the back buffer to the reader. Wait-free.
  void publish() noexcept {
    back_ = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel) &
            kIndex;
    published_.fetch_add(1, std::memory_order_relaxed);
  }
  /// Copy the weights and input scaling of `network` (same shape) into the back buffer and publish.
  void publish(const Network& network) noexcept {
    back().copy_from(network);
    publish();
  }

  // ---- reader side (one real-time thread) -------------------------------
  /// The newest complete weights. Wait-free, allocation-free. Returns true in
  /// `*swapped` when a new set was taken.
  const Network& acquire(bool* swapped = nullptr) noexcept {
    bool taken = false;
    if (middle_.load(std::memory_order_relaxed) & kFresh) {
      front_ = middle_.exchange(front_, std::memory_order_acq_rel) & kIndex;
      taken = true;
      taken_.fetch_add(1, std::memory_order_relaxed);
    }
    if (swapped != nullptr) *swapped = taken;
    return buffers_[front_];
  }
  /// The weights the reader holds now (reader thread only).
  const Network& current() const noexcept { return buffers_[front_]; }

  std::uint64_t published() const noexcept { return published_.load(std::memory_order_relaxed); }
  std::uint64_t taken() const noexcept { return taken_.load(std::memory_order_relaxed); }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<Network, 3> buffers_;
  std::uint8_t front_ = 0;  // reader-owned
  std::uint8_t back_ = 2;   // writer-owned
  std::atomic<std::uint8_t> middle_{1};
  std::atomic<std::uint64_t> published_{0};
  std::atomic<std::uint64_t> taken_{0};
};

}  // namespace wirefit
