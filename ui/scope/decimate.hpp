// Min/max decimation for drawing: the samples of a time range are split into `buckets`
// equal-width time buckets (one per pixel column, usually); each bucket contributes its
// minimum and its maximum, in the order they occurred, so a spike of one sample survives at
// any zoom and a line through the points covers exactly what the raw data would.
//
// Bucket b covers [t0 + b·w, t0 + (b+1)·w) with w = (t1 − t0)/buckets; a sample exactly on a
// boundary belongs to the later bucket, a sample at t1 to the last one. A range holding no
// more than 2·buckets samples is returned as is. One sample on each side just outside the
// range is kept too, so lines run to the plot edges.
//
// Threading: pure functions.
#pragma once

#include <cstddef>
#include <vector>

#include "ui/scope/ring_buffer.hpp"

namespace motorlab::ui {

struct ScopeSample {
  double t = 0;  // [s]
  double v = 0;  // channel unit
};

// Decimates buffer samples with t in [t0, t1] into out (cleared first). buckets >= 1.
void decimateMinMax(const RingBuffer<ScopeSample>& buffer, double t0, double t1,
                    std::size_t buckets, std::vector<ScopeSample>& out);

// A summary of kBlockSamples consecutive samples: their time span and their extremes (with
// the times they occurred). The scope keeps one ring of these beside the raw samples so a
// zoomed-out view (e.g. 10 minutes at 1 kHz on 1000 pixels) costs ~1/kBlockSamples as much.
inline constexpr std::size_t kBlockSamples = 32;
struct ScopeBlock {
  double t0 = 0, t1 = 0;  // first and last sample time [s]
  ScopeSample min, max;
};

// Accumulates samples into blocks of kBlockSamples.
class BlockBuilder {
 public:
  // Adds a sample; returns true when a block is complete (then block() holds it).
  bool add(const ScopeSample& s);
  const ScopeBlock& block() const { return m_block; }
  void clear() { m_count = 0; }

 private:
  ScopeBlock m_block;
  std::size_t m_count = 0;
};

// The same as decimateMinMax, but buckets are filled from whole blocks (each placed by its
// first sample's time, so a bucket edge is off by at most one block) and from the raw samples
// newer than the last block. Use it when the range holds many more samples than
// kBlockSamples per bucket; the extremes are still exact, with their true times.
void decimateMinMaxBlocks(const RingBuffer<ScopeBlock>& blocks, const RingBuffer<ScopeSample>& raw,
                          double t0, double t1, std::size_t buckets, std::vector<ScopeSample>& out);

}  // namespace motorlab::ui
