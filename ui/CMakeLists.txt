# ui/: the Qt Widgets GUI over app/ (DESIGN.md "The GUI"). ui/ sees links only as DeviceLink
# and serial ports as app::SerialPortEntry (app/link/link_factory.hpp).
find_package(Qt6 6.2 REQUIRED COMPONENTS Core Gui Widgets PrintSupport)  # QCustomPlot needs PrintSupport
find_package(QCustomPlotQt6 REQUIRED)
set(CMAKE_AUTOMOC ON)
set(CMAKE_AUTORCC ON)

# The plots' look (series pens, legends, palette), shared by the pages and the report figures.
add_library(motorlab_plot_style STATIC scope/plot_palette.cpp scope/plot_palette.hpp)
target_include_directories(motorlab_plot_style PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_plot_style PUBLIC Qt6::Widgets QCustomPlotQt6::QCustomPlotQt6
                                          PRIVATE motorlab_warnings)

add_library(motorlab_ui STATIC
  scope/ring_buffer.hpp
  scope/decimate.cpp scope/decimate.hpp
  scope/scope_widget.cpp scope/scope_widget.hpp
  scope/telemetry_scopes.cpp scope/telemetry_scopes.hpp
  connect/link_manager.cpp connect/link_manager.hpp
  pages/connect_page.cpp pages/connect_page.hpp
  pages/monitor_panel.cpp pages/monitor_panel.hpp
  pages/experiment_page.cpp pages/experiment_page.hpp
  pages/identify_page.cpp pages/identify_page.hpp
  pages/column_roles_dialog.cpp pages/column_roles_dialog.hpp
  pages/control_page.cpp pages/control_page.hpp
  pages/track_page.cpp pages/track_page.hpp
  pages/firmware_page.cpp pages/firmware_page.hpp
  protocol_text.hpp
  workflow/workspace.cpp workflow/workspace.hpp
  workflow/guided_demo.cpp workflow/guided_demo.hpp
  workflow/identify_worker.cpp workflow/identify_worker.hpp
  workflow/design_worker.cpp workflow/design_worker.hpp
  workflow/progress_eta.cpp workflow/progress_eta.hpp
  workflow/workflow_bar.cpp workflow/workflow_bar.hpp
  widget_state.cpp widget_state.hpp
  theme.cpp theme.hpp
  main_window.cpp main_window.hpp
  "${PROJECT_SOURCE_DIR}/resources/motorlab.qrc"
)
target_include_directories(motorlab_ui PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_ui PUBLIC motorlab_app motorlab_workflow motorlab_plot_style Qt6::Widgets QCustomPlotQt6::QCustomPlotQt6
                                  PRIVATE motorlab_warnings)
target_compile_definitions(motorlab_ui PRIVATE
                           MOTORLAB_VERSION="${PROJECT_VERSION}")

# The firmware images come from the separate cross build (the firmware preset). The Firmware
# page offers them from there and from the installation; cmake --install copies those that
# exist into share/motorlab/firmware (OPTIONAL: a host-only build installs without them).
include(GNUInstallDirs)
set(MOTORLAB_FIRMWARE_DIR "${PROJECT_SOURCE_DIR}/build/firmware/firmware"
    CACHE PATH "Where the firmware preset writes the images (installed when present)")
file(RELATIVE_PATH motorlab_firmware_rel "${CMAKE_INSTALL_FULL_BINDIR}"
     "${CMAKE_INSTALL_FULL_DATADIR}/motorlab/firmware")
target_link_libraries(motorlab_ui PUBLIC motorlab_flash)
target_compile_definitions(motorlab_ui PRIVATE
                           MOTORLAB_FIRMWARE_BUILD_DIR="${MOTORLAB_FIRMWARE_DIR}"
                           MOTORLAB_FIRMWARE_INSTALL_REL="${motorlab_firmware_rel}")
foreach(image motorlab-fw-stm32f407.bin motorlab-fw-stm32f407.elf motorlab-fw-qemu.elf
              motorlab-fw-qemu.bin)
  install(FILES "${MOTORLAB_FIRMWARE_DIR}/${image}" OPTIONAL
          DESTINATION "${CMAKE_INSTALL_DATADIR}/motorlab/firmware")
endforeach()

add_executable(motorlab main.cpp)
target_link_libraries(motorlab PRIVATE motorlab_ui motorlab_warnings)
target_compile_definitions(motorlab PRIVATE MOTORLAB_VERSION_STRING="${PROJECT_VERSION}")

install(TARGETS motorlab RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
install(FILES "${PROJECT_SOURCE_DIR}/resources/motorlab.desktop"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/applications")
install(FILES "${PROJECT_SOURCE_DIR}/resources/icons/motorlab.svg"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/icons/hicolor/scalable/apps")
install(FILES "${PROJECT_SOURCE_DIR}/resources/icons/motorlab-256.png"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/icons/hicolor/256x256/apps" RENAME motorlab.png)

# The replication report's figures (motorlab-cli replicate).
add_subdirectory(report)
