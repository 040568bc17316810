#include <iostream>

#include "planner/vap_stats_cli.hpp"

int main(int argc, char** argv) {
  return vap::planner::run_vap_stats(std::vector<std::string>(argv + 1, argv + argc), std::cout, std::cerr);
}
