#include <gtest/gtest.h>

#include "planner/task_loader.hpp"

TEST(Placeholder, Builds) { SUCCEED(); }
