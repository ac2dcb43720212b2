// The paper's identified model (Eq. 1): continuous time, input PWM duty [%], outputs wheel
// position [m] and speed [m/s]. The same numbers are in resources/models/paper-eq1.json, which
// the golden-value scripts read; a test checks the two agree.
#pragma once

#include "core/model/state_space.hpp"

namespace motorlab::model {

template <typename SS>
SS paperModel() {
  using S = typename SS::Scalar;
  SS m;
  m.A.resize(4, 4);
  m.A << S(-1.333), S(7.031), S(-0.42), S(-3.491),   //
      S(-2.939), S(-1.179), S(14.85), S(0.9376),     //
      S(-3.443), S(-20.04), S(-28.43), S(0.1822),    //
      S(-2.551), S(-5.397), S(-70.18), S(-11.46);
  m.B.resize(4, 1);
  m.B << S(-0.3208), S(0.3304), S(-0.2069), S(-1.852);
  m.C.resize(2, 4);
  m.C << S(104), S(-74.58), S(50.87), S(-36.96),  //
      S(0.3189), S(1.599), S(-0.8143), S(0.5318);
  m.D.setZero(2, 1);
  m.ts = S(0);
  return m;
}

}  // namespace motorlab::model
