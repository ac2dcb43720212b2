// SET_MODEL from a discrete model held in doubles (host side: the GUI, the CLI, tests). The
// frame carries float32; the device validates what it receives.
#pragma once

#include <cstddef>

#include "core/model/state_space.hpp"
#include "core/protocol/messages.hpp"

namespace motorlab::protocol {

template <typename SS>
SetModel setModelFrom(const SS& d) {
  SetModel m;
  m.nx = static_cast<std::uint8_t>(d.nx());
  m.nu = static_cast<std::uint8_t>(d.nu());
  m.ny = static_cast<std::uint8_t>(d.ny());
  m.ts = static_cast<float>(d.ts);
  for (int i = 0; i < d.nx(); ++i) {
    for (int j = 0; j < d.nx(); ++j) m.a[static_cast<std::size_t>(i * d.nx() + j)] = static_cast<float>(d.A(i, j));
    m.b[static_cast<std::size_t>(i)] = static_cast<float>(d.B(i, 0));
  }
  for (int i = 0; i < d.ny(); ++i) {
    for (int j = 0; j < d.nx(); ++j) m.c[static_cast<std::size_t>(i * d.nx() + j)] = static_cast<float>(d.C(i, j));
  }
  return m;
}

}  // namespace motorlab::protocol
