add_executable(vap-plan vap_plan_main.cpp)
target_link_libraries(vap-plan PRIVATE vap::planner vap::warnings)
