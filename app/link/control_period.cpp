#include "app/link/control_period.hpp"

#include "firmware/app/device.hpp"

namespace motorlab::app {

double firmwareControlPeriodS() {
  return firmware::kControlPeriodUs * 1e-6;
}

}  // namespace motorlab::app
