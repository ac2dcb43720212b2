# Host-only: the device's control period on the host (estimator -> MPC -> rig), with the
# identification of the rig it runs on, for evaluating estimators against the encoder.
add_library(motorlab_sim STATIC rig.cpp)
target_link_libraries(motorlab_sim PUBLIC motorlab_ident motorlab_core_host PRIVATE motorlab_warnings)
