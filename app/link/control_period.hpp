// The device's control period, as its HELLO_ACK reports it: the one source of Ts on the host.
// Before any device has answered, a preview (the Experiment page's excitation, the Control
// page's design) uses the firmware's own period.
#pragma once

#include "app/link/device_link.hpp"

namespace motorlab::app {

// The firmware's period [s] (firmware/app's kControlPeriodUs), for previews before a device
// has answered.
double firmwareControlPeriodS();

// The period [s] the connected device reported; 0 when there is no link or no HELLO_ACK yet.
inline double reportedControlPeriodS(const DeviceLink* link) {
  if (link == nullptr || !link->hasDeviceInfo() || link->deviceInfo().controlPeriodUs == 0)
    return 0.0;
  return link->deviceInfo().controlPeriodUs * 1e-6;
}

// The reported period, or the firmware's when no device has reported one.
inline double controlPeriodS(const DeviceLink* link) {
  const double reported = reportedControlPeriodS(link);
  return reported > 0 ? reported : firmwareControlPeriodS();
}

}  // namespace motorlab::app
