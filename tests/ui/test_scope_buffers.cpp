// The scope's ring buffer and min/max decimation: values that could be wrong.
#include <QTest>
#include <algorithm>
#include <cmath>

#include "ui/scope/decimate.hpp"
#include "ui/scope/ring_buffer.hpp"

using motorlab::ui::decimateMinMax;
using motorlab::ui::RingBuffer;
using motorlab::ui::ScopeSample;

namespace {
RingBuffer<ScopeSample> ramp(std::size_t capacity, int n, double dt = 1.0) {
  RingBuffer<ScopeSample> b(capacity);
  for (int i = 0; i < n; ++i) b.push({i * dt, static_cast<double>(i)});
  return b;
}
const auto kT = [](const ScopeSample& s) { return s.t; };
}  // namespace

class TestScopeBuffers : public QObject {
  Q_OBJECT

 private slots:
  void ringBufferKeepsTheNewestInOrderAfterWrapping() {
    // GIVEN capacity 5, WHEN 12 samples are pushed, THEN it holds 7..11, oldest first.
    RingBuffer<int> b(5);
    for (int i = 0; i < 12; ++i) b.push(i);
    QCOMPARE(b.size(), std::size_t{5});
    QCOMPARE(b.totalPushed(), std::size_t{12});
    for (std::size_t i = 0; i < 5; ++i) QCOMPARE(b[i], static_cast<int>(7 + i));
    QCOMPARE(b.front(), 7);
    QCOMPARE(b.back(), 11);
    b.clear();
    QVERIFY(b.empty());
    b.push(42);
    QCOMPARE(b.front(), 42);
    QCOMPARE(b.back(), 42);
  }

  void ringBufferBinarySearchAcrossTheWrap() {
    auto b = ramp(8, 13);  // holds t = 5..12, physically wrapped
    QCOMPARE(b.lowerBound(5.0, kT), std::size_t{0});
    QCOMPARE(b.lowerBound(7.5, kT), std::size_t{3});  // t = 8
    QCOMPARE(b.upperBound(8.0, kT), std::size_t{4});  // past t = 8
    QCOMPARE(b.lowerBound(100.0, kT), std::size_t{8});
    QCOMPARE(b.upperBound(1.0, kT), std::size_t{0});
  }

  void fewSamplesPassThroughWithTheirNeighbours() {
    auto b = ramp(100, 20);
    std::vector<ScopeSample> out;
    decimateMinMax(b, 5.0, 9.0, 10, out);  // 5 samples <= 2 * 10 buckets
    // 4 (left neighbour), 5..9, 10 (right neighbour)
    QCOMPARE(out.size(), std::size_t{7});
    QCOMPARE(out.front().t, 4.0);
    QCOMPARE(out.back().t, 10.0);
    for (std::size_t i = 0; i < out.size(); ++i) QCOMPARE(out[i].t, 4.0 + static_cast<double>(i));
  }

  void minAndMaxOfEveryBucketSurviveInTimeOrder() {
    // 1000 samples of a zero signal with one-sample spikes; 10 buckets of 100 samples.
    RingBuffer<ScopeSample> b(2000);
    for (int i = 0; i < 1000; ++i) {
      double v = 0;
      if (i == 150) v = 7;   // bucket 1: a maximum ...
      if (i == 120) v = -3;  // ... after a minimum
      if (i == 777) v = -9;  // bucket 7: only a minimum
      b.push({i * 0.001, v});
    }
    std::vector<ScopeSample> out;
    decimateMinMax(b, 0.0, 0.999, 10, out);
    QVERIFY(out.size() <= 2 * 10);
    const auto has = [&](double t, double v) {
      return std::any_of(out.begin(), out.end(), [&](const ScopeSample& s) {
        return std::abs(s.t - t) < 1e-12 && s.v == v;
      });
    };
    QVERIFY(has(0.120, -3));
    QVERIFY(has(0.150, 7));
    QVERIFY(has(0.777, -9));
    QVERIFY(std::is_sorted(out.begin(), out.end(),
                           [](const ScopeSample& a, const ScopeSample& c) { return a.t < c.t; }));
    // The global extremes are those of the raw data.
    const auto [mn, mx] =
        std::minmax_element(out.begin(), out.end(),
                            [](const ScopeSample& a, const ScopeSample& c) { return a.v < c.v; });
    QCOMPARE(mn->v, -9.0);
    QCOMPARE(mx->v, 7.0);
  }

  void aSampleOnABoundaryBelongsToTheLaterBucket() {
    // Range [0, 10], 5 buckets of width 2. Values: t = 2 is large, t = 1.999 small. If t = 2
    // fell into bucket 0, bucket 0 would report it and bucket 1 would lose its maximum.
    RingBuffer<ScopeSample> b(100);
    const double ts[] = {0.0, 0.5, 1.0, 1.999, 2.0, 2.5, 3.0, 3.5,
                         4.0, 5.0, 6.0, 7.0,   8.0, 9.0, 10.0};
    for (double t : ts) b.push({t, t == 2.0 ? 100.0 : (t == 1.999 ? -100.0 : t)});
    std::vector<ScopeSample> out;
    decimateMinMax(b, 0.0, 10.0, 5, out);  // 15 samples > 10: decimated
    // Bucket 0 = [0, 2): min -100 at 1.999, max 1.0 at 1.0 -> emitted as (1.0, 1.0), (1.999, -100).
    // Bucket 1 = [2, 4): max 100 at 2.0, min 2.5 at 2.5.
    // Bucket 4 = [8, 10] holds t = 10 (the end is inclusive).
    QCOMPARE(out.size(), std::size_t{10});
    QCOMPARE(out[0].t, 1.0);
    QCOMPARE(out[1].t, 1.999);
    QCOMPARE(out[1].v, -100.0);
    QCOMPARE(out[2].t, 2.0);
    QCOMPARE(out[2].v, 100.0);
    QCOMPARE(out[3].t, 2.5);
    QCOMPARE(out[8].t, 8.0);
    QCOMPARE(out[9].t, 10.0);
  }

  void decimationOfAWrappedBufferSeesOnlyHeldSamples() {
    // Capacity 1000, 2500 pushed: held t = 1500..2499 (value = t). Decimate all of it.
    auto b = ramp(1000, 2500);
    std::vector<ScopeSample> out;
    decimateMinMax(b, 0.0, 3000.0, 50, out);
    QVERIFY(!out.empty());
    QVERIFY(out.size() <= 100);
    QCOMPARE(out.front().v, 1500.0);  // the oldest held sample, not an overwritten one
    QCOMPARE(out.back().v, 2499.0);
    for (const auto& s : out) QVERIFY(s.t >= 1500.0 && s.t <= 2499.0);
    // A range inside the held data, across the physical wrap point.
    decimateMinMax(b, 1990.0, 2010.0, 4, out);  // 21 samples, 4 buckets of 5 s
    QCOMPARE(out.front().t, 1989.0);            // left neighbour
    QCOMPARE(out.back().t, 2011.0);             // right neighbour
    QCOMPARE(out[1].t, 1990.0);                 // bucket 0 min
    QCOMPARE(out[2].t, 1994.0);                 // bucket 0 max (its last sample)
  }

  void blockDecimationKeepsTheExtremesWithTheirTimes() {
    // 200 000 samples (a wrapped ring of 100 000 plus its blocks), 100 buckets.
    RingBuffer<ScopeSample> raw(100'000);
    RingBuffer<motorlab::ui::ScopeBlock> blocks(100'000 / motorlab::ui::kBlockSamples + 1);
    motorlab::ui::BlockBuilder builder;
    for (int i = 0; i < 200'000 + 17; ++i) {  // 17: a partial block at the end
      double v = std::sin(i * 1e-3);
      if (i == 150'001) v = 40;   // a one-sample spike inside a block
      if (i == 200'010) v = -40;  // one in the unsummarised tail
      const ScopeSample s{i * 1e-3, v};
      raw.push(s);
      if (builder.add(s)) blocks.push(builder.block());
    }
    std::vector<ScopeSample> fast, exact;
    motorlab::ui::decimateMinMaxBlocks(blocks, raw, 100.0, 200.016, 100, fast);
    decimateMinMax(raw, 100.0, 200.016, 100, exact);
    QVERIFY(fast.size() <= 2 * 100 + 2);
    const auto at = [](const std::vector<ScopeSample>& v, double t) {
      return std::find_if(v.begin(), v.end(),
                          [&](const ScopeSample& s) { return std::abs(s.t - t) < 1e-9; });
    };
    QVERIFY(at(fast, 150.001) != fast.end());
    QCOMPARE(at(fast, 150.001)->v, 40.0);
    QVERIFY(at(fast, 200.010) != fast.end());
    QCOMPARE(at(fast, 200.010)->v, -40.0);
    QVERIFY(std::is_sorted(fast.begin(), fast.end(),
                           [](const ScopeSample& a, const ScopeSample& c) { return a.t < c.t; }));
    // Overall extremes equal the exact decimation's.
    const auto cmp = [](const ScopeSample& a, const ScopeSample& c) { return a.v < c.v; };
    QCOMPARE(std::max_element(fast.begin(), fast.end(), cmp)->v,
             std::max_element(exact.begin(), exact.end(), cmp)->v);
    QCOMPARE(std::min_element(fast.begin(), fast.end(), cmp)->v,
             std::min_element(exact.begin(), exact.end(), cmp)->v);
  }

  void emptyOrInvertedRangesGiveNothing() {
    RingBuffer<ScopeSample> empty(10);
    std::vector<ScopeSample> out{{1, 1}};
    decimateMinMax(empty, 0, 1, 10, out);
    QVERIFY(out.empty());
    auto b = ramp(10, 10);
    decimateMinMax(b, 5, 4, 10, out);
    QVERIFY(out.empty());
  }
};

QTEST_GUILESS_MAIN(TestScopeBuffers)
#include "test_scope_buffers.moc"
