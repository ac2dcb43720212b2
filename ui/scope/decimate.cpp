#include "ui/scope/decimate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace motorlab::ui {

void decimateMinMax(const RingBuffer<ScopeSample>& buffer, double t0, double t1,
                    std::size_t buckets, std::vector<ScopeSample>& out) {
  out.clear();
  if (buffer.empty() || !(t1 >= t0)) return;
  buckets = std::max<std::size_t>(buckets, 1);
  const auto key = [](const ScopeSample& s) { return s.t; };
  const std::size_t begin = buffer.lowerBound(t0, key);
  const std::size_t end = buffer.upperBound(t1, key);  // one past the last inside
  if (begin > 0) out.push_back(buffer[begin - 1]);
  const std::size_t n = end - begin;
  if (n <= 2 * buckets || t1 == t0) {
    for (std::size_t i = begin; i < end; ++i) out.push_back(buffer[i]);
  } else {
    const double width = (t1 - t0) / static_cast<double>(buckets);
    std::size_t i = begin;
    while (i < end) {
      // The bucket of sample i, and where it ends.
      auto b = static_cast<std::size_t>(std::floor((buffer[i].t - t0) / width));
      b = std::min(b, buckets - 1);
      const double bucketEnd = (b + 1 == buckets) ? t1 : t0 + static_cast<double>(b + 1) * width;
      std::size_t iMin = i, iMax = i;
      std::size_t j = i + 1;
      for (; j < end && (buffer[j].t < bucketEnd || b + 1 == buckets); ++j) {
        if (buffer[j].v < buffer[iMin].v) iMin = j;
        if (buffer[j].v > buffer[iMax].v) iMax = j;
      }
      if (iMin == iMax) {
        out.push_back(buffer[iMin]);
      } else {
        out.push_back(buffer[std::min(iMin, iMax)]);
        out.push_back(buffer[std::max(iMin, iMax)]);
      }
      i = j;
    }
  }
  if (end < buffer.size()) out.push_back(buffer[end]);
}

bool BlockBuilder::add(const ScopeSample& s) {
  if (m_count == 0) {
    m_block.t0 = s.t;
    m_block.min = s;
    m_block.max = s;
  } else {
    if (s.v < m_block.min.v) m_block.min = s;
    if (s.v > m_block.max.v) m_block.max = s;
  }
  m_block.t1 = s.t;
  if (++m_count < kBlockSamples) return false;
  m_count = 0;
  return true;
}

void decimateMinMaxBlocks(const RingBuffer<ScopeBlock>& blocks, const RingBuffer<ScopeSample>& raw,
                          double t0, double t1, std::size_t buckets,
                          std::vector<ScopeSample>& out) {
  out.clear();
  if (raw.empty() || !(t1 > t0)) return;
  buckets = std::max<std::size_t>(buckets, 1);
  const double width = (t1 - t0) / static_cast<double>(buckets);
  struct Bucket {
    bool used = false;
    ScopeSample min, max;
  };
  std::vector<Bucket> acc(buckets);
  const auto put = [&](double key, const ScopeSample& mn, const ScopeSample& mx) {
    auto b = static_cast<std::size_t>(std::floor((key - t0) / width));
    b = std::min(b, buckets - 1);
    Bucket& k = acc[b];
    if (!k.used) {
      k = {true, mn, mx};
      return;
    }
    if (mn.v < k.min.v) k.min = mn;
    if (mx.v > k.max.v) k.max = mx;
  };
  const auto blockStart = [](const ScopeBlock& b) { return b.t0; };
  const std::size_t bBegin = blocks.lowerBound(t0, blockStart);
  const std::size_t bEnd = blocks.upperBound(t1, blockStart);
  for (std::size_t i = bBegin; i < bEnd; ++i) put(blocks[i].t0, blocks[i].min, blocks[i].max);
  // Raw samples not yet summarised (newer than the last block), inside the range.
  const auto key = [](const ScopeSample& x) { return x.t; };
  const double after = blocks.empty() ? -std::numeric_limits<double>::infinity() : blocks.back().t1;
  std::size_t i = raw.upperBound(std::max(after, t0 - width), key);
  for (; i < raw.size() && raw[i].t <= t1; ++i)
    if (raw[i].t >= t0) put(raw[i].t, raw[i], raw[i]);

  const std::size_t begin = raw.lowerBound(t0, key);
  if (begin > 0) out.push_back(raw[begin - 1]);
  for (const Bucket& k : acc) {
    if (!k.used) continue;
    if (k.min.t == k.max.t) {
      out.push_back(k.min);
    } else if (k.min.t < k.max.t) {
      out.push_back(k.min);
      out.push_back(k.max);
    } else {
      out.push_back(k.max);
      out.push_back(k.min);
    }
  }
  const std::size_t end = raw.upperBound(t1, key);
  if (end < raw.size()) out.push_back(raw[end]);
}

}  // namespace motorlab::ui
