add_executable(vap-plan vap_plan_main.cpp)
target_link_libraries(vap-plan PRIVATE vap::planner vap::warnings)

add_executable(vap-vision vap_vision_main.cpp)
target_link_libraries(vap-vision PRIVATE vap::vision vap::warnings)

add_executable(vision-eval vision_eval_main.cpp)
target_link_libraries(vision-eval PRIVATE vap::vision vap::warnings)
