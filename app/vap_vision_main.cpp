#include <iostream>

#include "vision/vap_vision_cli.hpp"

int main(int argc, char** argv) {
  return vap::vision::run_vap_vision(std::vector<std::string>(argv + 1, argv + argc), std::cout, std::cerr);
}
