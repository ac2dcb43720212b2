# ui/report: the replication report's figures, drawn with QCustomPlot offscreen. motorlab-cli
# (cli/) links it for `replicate`; the data comes from app/workflow.
if(NOT TARGET motorlab_workflow)
  return()
endif()
add_library(motorlab_figures STATIC figures.cpp figures.hpp)
target_include_directories(motorlab_figures PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_figures PUBLIC motorlab_workflow motorlab_plot_style Qt6::Widgets Qt6::PrintSupport
                                              QCustomPlotQt6::QCustomPlotQt6
                                       PRIVATE motorlab_warnings)
