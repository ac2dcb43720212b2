# ui/: the Qt Widgets GUI over app/ (DESIGN.md "The GUI"). ui/ sees links only as DeviceLink
# and serial ports as app::SerialPortEntry (app/link/link_factory.hpp).
find_package(Qt6 6.2 REQUIRED COMPONENTS Core Gui Widgets PrintSupport)  # QCustomPlot needs PrintSupport
find_package(QCustomPlotQt6 REQUIRED)
set(CMAKE_AUTOMOC ON)
set(CMAKE_AUTORCC ON)

add_library(motorlab_ui STATIC
  scope/ring_buffer.hpp
  scope/decimate.cpp scope/decimate.hpp
  scope/scope_widget.cpp scope/scope_widget.hpp
  connect/link_manager.cpp connect/link_manager.hpp
  pages/connect_page.cpp pages/connect_page.hpp
  pages/monitor_panel.cpp pages/monitor_panel.hpp
  pages/placeholder_page.cpp pages/placeholder_page.hpp
  protocol_text.hpp
  workflow/workspace.cpp workflow/workspace.hpp
  theme.cpp theme.hpp
  main_window.cpp main_window.hpp
  "${PROJECT_SOURCE_DIR}/resources/motorlab.qrc"
)
target_include_directories(motorlab_ui PUBLIC "${PROJECT_SOURCE_DIR}")
target_link_libraries(motorlab_ui PUBLIC motorlab_app motorlab_workflow Qt6::Widgets QCustomPlotQt6::QCustomPlotQt6
                                  PRIVATE motorlab_warnings)
target_compile_definitions(motorlab_ui PRIVATE
                           MOTORLAB_VERSION="${PROJECT_VERSION}")

add_executable(motorlab main.cpp)
target_link_libraries(motorlab PRIVATE motorlab_ui motorlab_warnings)
target_compile_definitions(motorlab PRIVATE MOTORLAB_VERSION_STRING="${PROJECT_VERSION}")

include(GNUInstallDirs)
install(TARGETS motorlab RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}")
install(FILES "${PROJECT_SOURCE_DIR}/resources/motorlab.desktop"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/applications")
install(FILES "${PROJECT_SOURCE_DIR}/resources/icons/motorlab.svg"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/icons/hicolor/scalable/apps")
install(FILES "${PROJECT_SOURCE_DIR}/resources/icons/motorlab-256.png"
        DESTINATION "${CMAKE_INSTALL_DATADIR}/icons/hicolor/256x256/apps" RENAME motorlab.png)
