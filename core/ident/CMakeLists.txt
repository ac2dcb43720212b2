# Host-only system identification: dataset and CSV, preprocessing, subspace, prediction-error
# refinement, validation and model export. Double precision, dynamic sizes, no exceptions.
add_library(motorlab_ident STATIC
  dataset.cpp
  preprocess.cpp
  subspace.cpp
  pem.cpp
  identify.cpp
  validate.cpp
  model_file.cpp
  friction.cpp
  motor.cpp
)
target_link_libraries(motorlab_ident PUBLIC motorlab_core_host PRIVATE motorlab_json_file motorlab_warnings)
