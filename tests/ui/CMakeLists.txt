# ui/ tests: QtTest, offscreen (QT_QPA_PLATFORM=offscreen), each a ctest entry.
find_package(Qt6 REQUIRED COMPONENTS Test Widgets)

motorlab_add_qt_test(test_ui_scope_buffers motorlab_ui test_scope_buffers.cpp)
motorlab_add_qt_test(test_ui_scope_widget motorlab_ui test_scope_widget.cpp)
motorlab_add_qt_test(test_ui_main_window motorlab_ui test_main_window.cpp)
