#include "wirefit/proto/snapshot_assembler.hpp"

#include <algorithm>

namespace wirefit::proto {

void SnapshotAssembler::start(const SnapshotChunk& c) {
  if (active_ && !done_) ++counters_.abandoned;  // a newer snapshot replaces a partial one
  active_ = true;
  done_ = false;
  id_ = c.snapshot_id;
  total_ = c.total_size;
  count_ = c.count;
  received_ = 0;
  chunk_bytes_ = (static_cast<std::size_t>(total_) + count_ - 1) / count_;
  buffer_.assign(total_, 0);
  have_.assign(count_, false);
}

SnapshotAssembler::Result SnapshotAssembler::add(const SnapshotChunk& c) {
  ++counters_.chunks;
  just_completed_ = false;
  if (active_ && c.snapshot_id < id_) {
    ++counters_.stale;
    return Result::stale;
  }
  if (exact_ && c.total_size != max_total_) {
    ++counters_.wrong_size;
    return Result::wrong_size;
  }
  if (!active_ || c.snapshot_id > id_) {
    if (c.total_size > max_total_) {
      ++counters_.too_large;
      return Result::too_large;
    }
    // Every chunk but the last holds ceil(total / count) bytes; the last, the rest (> 0).
    const std::size_t each = (static_cast<std::size_t>(c.total_size) + c.count - 1) / c.count;
    if (c.count == 0 || each * (c.count - 1u) >= c.total_size) {
      ++counters_.inconsistent;
      return Result::inconsistent;
    }
    start(c);
  }
  if (done_) {
    ++counters_.duplicates;
    return Result::duplicate;
  }
  if (c.total_size != total_ || c.count != count_ || c.index >= count_) {
    ++counters_.inconsistent;
    return Result::inconsistent;
  }
  const std::size_t from = c.index * chunk_bytes_;
  const std::size_t expected =
      c.index + 1u == count_ ? static_cast<std::size_t>(total_) - from : chunk_bytes_;
  if (c.bytes.size() != expected) {
    ++counters_.inconsistent;
    return Result::inconsistent;
  }
  if (have_[c.index]) {
    ++counters_.duplicates;
    return Result::duplicate;
  }
  std::copy(c.bytes.begin(), c.bytes.end(), buffer_.begin() + static_cast<std::ptrdiff_t>(from));
  have_[c.index] = true;
  if (++received_ < count_) return Result::incomplete;
  done_ = true;
  ++counters_.completed;
  kept_before_ = kept_;
  kept_id_before_ = kept_id_;
  kept_ = true;
  kept_id_ = id_;
  just_completed_ = true;
  return Result::complete;
}

void SnapshotAssembler::refuse() noexcept {
  if (!just_completed_) return;  // only the snapshot just completed
  just_completed_ = false;
  kept_ = kept_before_;
  kept_id_ = kept_id_before_;
  active_ = kept_;  // as after the last snapshot kept: its id and older are stale, newer start anew
  id_ = kept_id_;
  ++counters_.refused;
}

}  // namespace wirefit::proto
