#include <iostream>

#include "planner/vap_plan_cli.hpp"

int main(int argc, char** argv) {
  return vap::planner::run_vap_plan(std::vector<std::string>(argv + 1, argv + argc), std::cout, std::cerr);
}
