// roscpp's XML-RPC server (xmlrpcpp's XmlRpcSocket::bind) listens on every
// interface whatever ROS_IP says, while its TCPROS and UDPROS sockets, and
// rospy's and rosmaster's servers, bind to the loopback address when the
// node's host (ROS_IP, ROS_HOSTNAME, __ip, __hostname) is a loopback name.
// This definition, linked into each ROS executable, takes the place of
// xmlrpcpp's (the library calls it through the PLT) and follows the same rule,
// so a node on a private loopback master is out of reach of the network.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <ros/network.h>
#include <sys/socket.h>
#include <xmlrpcpp/XmlRpcSocket.h>

#include <cstdint>
#include <string>

namespace {

bool host_is_loopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

}  // namespace

namespace XmlRpc {

bool XmlRpcSocket::bind(int fd, int port) {
  const bool loopback = host_is_loopback(ros::network::getHost());
  if (s_use_ipv6_) {
    sockaddr_in6 address{};
    address.sin6_family = AF_INET6;
    address.sin6_addr = loopback ? in6addr_loopback : in6addr_any;
    address.sin6_port = htons(static_cast<std::uint16_t>(port));
    return ::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
  }
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(loopback ? INADDR_LOOPBACK : INADDR_ANY);
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  return ::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) == 0;
}

}  // namespace XmlRpc
