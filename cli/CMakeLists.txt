# motorlab-cli: every workflow step as a command. Its own folder because it links both app/
# (the workflow) and ui/report (the figures, QCustomPlot), and app/ must not depend on ui/.
if(NOT TARGET motorlab_figures)
  return()
endif()
add_executable(motorlab-cli main.cpp)
target_link_libraries(motorlab-cli PRIVATE motorlab_workflow motorlab_flash motorlab_figures
                                           motorlab_command_options motorlab_warnings)
include(GNUInstallDirs)
install(TARGETS motorlab-cli RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
