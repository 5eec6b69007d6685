#pragma once
/// @file
/// The client's resend buffer (PROTOCOL.md §6): every experience is numbered
/// in the order sent, and the last `capacity` of them are kept, encoded, until
/// every server has made them durable, so that a server that lost some (a
/// datagram dropped, a restart) gets them again. Experience n lives at slot
/// n % capacity. Allocated once; the I/O thread's.

#include <cstdint>
#include <span>
#include <vector>

#include "wirefit/common/experience_queue.hpp"
#include "wirefit/proto/datagram.hpp"

namespace wirefit {

class ResendRing {
 public:
  ResendRing(int state_size, int action_size, std::size_t capacity);

  /// Experiences numbered so far: the number the next one gets.
  std::uint64_t numbered() const noexcept { return next_; }
  std::size_t capacity() const noexcept { return capacity_; }
  /// The lowest experience number still held.
  std::uint64_t oldest_held() const noexcept { return next_ > capacity_ ? next_ - capacity_ : 0; }
  /// Number and keep one experience; its number. It overwrites number - capacity when that was held.
  std::uint64_t store(const ExperienceView& e);
  /// The experiences numbered [from, to), all held, appended to the batch `writer` is writing.
  void add_to(proto::ExperienceBatchWriter& writer, std::uint64_t from, std::uint64_t to) const;

 private:
  std::size_t state_size_, action_size_, record_bytes_, capacity_;
  std::vector<std::uint8_t> slots_, encoded_;
  std::uint64_t next_ = 0;
};

}  // namespace wirefit
