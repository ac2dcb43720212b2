// The device instantiation: compiled into motorlab_core so that the firmware build checks the
// float path with -Werror=double-promotion. The host instantiates double where it is used.
#include "core/plant/plant.hpp"

namespace motorlab::plant {

template struct PlantParams<float>;
template class Plant<float>;
template Status validate<float>(const PlantParams<float>&);

}  // namespace motorlab::plant
