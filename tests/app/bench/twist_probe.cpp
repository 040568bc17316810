// twist_probe: the separate subscriber process of link_bench. Subscribes
// arm/cmd_vel (geometry_msgs/Twist, TCP_NODELAY) and
// prints, on stdout, one line per message whose linear.x differs from the
// previous message's:
//
//   <CLOCK_MONOTONIC ns at the callback> <linear.x>
//
// plus `# connected` before the first such line. Lines are flushed at once
// (stdout is a pipe to link_bench). Runs until SIGINT/SIGTERM or ROS shuts
// down. Exit 1 when the master does not answer within --master-timeout s.
#include <geometry_msgs/Twist.h>
#include <ros/ros.h>
#include <time.h>

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

double g_previous = std::nan("");
bool g_connected = false;

void on_twist(const geometry_msgs::Twist::ConstPtr& msg) {
  const std::int64_t now = monotonic_ns();
  const double x = msg->linear.x;
  if (!g_connected) {
    std::printf("# connected\n");
    g_connected = true;
  }
  if (std::isnan(g_previous) || x != g_previous) {
    std::printf("%" PRId64 " %.9g\n", now, x);
    std::fflush(stdout);
  }
  g_previous = x;
}

}  // namespace

int main(int argc, char** argv) {
  double master_timeout_s = 10.0;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "-h") == 0 || std::strcmp(argv[i], "--help") == 0) {
      std::printf(
          "Usage: twist_probe [--master-timeout S] [ROS remappings]\n"
          "Prints '<CLOCK_MONOTONIC ns> <linear.x>' for every arm/cmd_vel Twist whose\n"
          "linear.x differs from the previous one (link_bench reads it).\n");
      return 0;
    }
    if (std::strcmp(argv[i], "--master-timeout") == 0 && i + 1 < argc) master_timeout_s = std::atof(argv[++i]);
  }
  ros::init(argc, argv, "vap_twist_probe", ros::init_options::AnonymousName);
  if (!ros::master::check()) {
    const ros::WallTime deadline = ros::WallTime::now() + ros::WallDuration(master_timeout_s);
    while (!ros::master::check()) {
      if (ros::WallTime::now() > deadline) {
        std::fprintf(stderr, "twist_probe: no ROS master at %s\n", ros::master::getURI().c_str());
        return 1;
      }
      ros::WallDuration(0.1).sleep();
    }
  }
  ros::NodeHandle nh;
  ros::Subscriber sub = nh.subscribe("arm/cmd_vel", 100, on_twist, ros::TransportHints().tcpNoDelay());
  ros::spin();
  return 0;
}
