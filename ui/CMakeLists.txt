# The operator station's widgets (Qt6 Widgets + Charts), namespace vap::ui.
# Headers are listed so that AUTOMOC finds their Q_OBJECT classes.
find_package(Qt6 REQUIRED COMPONENTS Widgets Charts)

add_library(vap_ui STATIC
  include/ui/image_convert.hpp src/image_convert.cpp
  include/ui/camera_hud.hpp src/camera_hud.cpp
  include/ui/autonomy_panel.hpp src/autonomy_panel.cpp
  include/ui/plan_view.hpp src/plan_view.cpp
  include/ui/status_panel.hpp src/status_panel.cpp
  include/ui/task_strip.hpp src/task_strip.cpp
  include/ui/experimenter_panel.hpp src/experimenter_panel.cpp
  include/ui/main_window.hpp src/main_window.cpp
  include/ui/key_filter.hpp src/key_filter.cpp
)
add_library(vap::ui ALIAS vap_ui)
set_target_properties(vap_ui PROPERTIES AUTOMOC ON)
target_include_directories(vap_ui PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(vap_ui PUBLIC Qt6::Widgets Qt6::Charts vap::planner vap::vision vap::teleop PRIVATE vap::warnings)
