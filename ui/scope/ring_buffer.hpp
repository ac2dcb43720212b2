// RingBuffer: a fixed-capacity FIFO of samples for the scope. Pushing into a full buffer
// overwrites the oldest sample; nothing allocates after construction. Logical index 0 is the
// oldest sample still held, size() - 1 the newest.
//
// Threading: none. A RingBuffer belongs to one thread (the scope's, i.e. the GUI thread).
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

namespace motorlab::ui {

template <typename T>
class RingBuffer {
 public:
  explicit RingBuffer(std::size_t capacity) : m_data(std::max<std::size_t>(capacity, 1)) {}

  std::size_t capacity() const { return m_data.size(); }
  std::size_t size() const { return m_size; }
  bool empty() const { return m_size == 0; }
  // Samples pushed since construction or clear(), including those overwritten since.
  std::size_t totalPushed() const { return m_pushed; }

  void push(const T& value) {
    m_data[m_head] = value;
    m_head = (m_head + 1) % m_data.size();
    if (m_size < m_data.size()) ++m_size;
    ++m_pushed;
  }

  void clear() {
    m_head = 0;
    m_size = 0;
    m_pushed = 0;
  }

  // i in [0, size()): 0 is the oldest.
  const T& operator[](std::size_t i) const {
    const std::size_t start = (m_head + m_data.size() - m_size) % m_data.size();
    return m_data[(start + i) % m_data.size()];
  }
  const T& front() const { return (*this)[0]; }
  const T& back() const { return (*this)[m_size - 1]; }

  // First logical index whose key(sample) is not less than k, for samples sorted by key.
  template <typename Key, typename KeyOf>
  std::size_t lowerBound(const Key& k, KeyOf keyOf) const {
    std::size_t lo = 0, hi = m_size;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (keyOf((*this)[mid]) < k)
        lo = mid + 1;
      else
        hi = mid;
    }
    return lo;
  }
  // First logical index whose key is greater than k.
  template <typename Key, typename KeyOf>
  std::size_t upperBound(const Key& k, KeyOf keyOf) const {
    std::size_t lo = 0, hi = m_size;
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (k < keyOf((*this)[mid]))
        hi = mid;
      else
        lo = mid + 1;
    }
    return lo;
  }

 private:
  std::vector<T> m_data;
  std::size_t m_head = 0;  // where the next sample goes
  std::size_t m_size = 0;
  std::size_t m_pushed = 0;
};

}  // namespace motorlab::ui
