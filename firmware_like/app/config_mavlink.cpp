// The mavlink.* keys of the config (docs/configuration.md, "mavlink"): live pose output to
// a flight controller (mavlink_output.hpp).
#include <arpa/inet.h>

#include <cmath>

#include "firmware_like/app/config_reader.hpp"

namespace swba::app::config_detail {

void ReadMavlinkKeys(Reader& r, MavlinkConfig* out) {
  MavlinkConfig& m = *out;
  r.Bool("mavlink.enabled", &m.enabled);
  r.Text("mavlink.address", m.address, sizeof(m.address));
  in_addr a{};
  if (r.status().ok() && inet_pton(AF_INET, m.address, &a) != 1) {
    r.FailPlain(Status(StatusCode::kInvalidArgument, "not an IPv4 address", "mavlink.address"),
                "an IPv4 address in dotted-quad form (e.g. 127.0.0.1)");
  }
  r.Integer("mavlink.port", 1, 65535, &m.port);
  r.Number("mavlink.rate_hz", 0.1, 1000.0, &m.rate_hz);
  r.Integer("mavlink.system_id", 1, 255, &m.system_id);
  r.Integer("mavlink.component_id", 1, 255, &m.component_id);
  static const char* const kFrames[] = {"local_ned", "local_frd", nullptr};
  r.Choice("mavlink.frame", kFrames, &m.frame);
  double t[16];
  if (r.Numbers("mavlink.T_body_camera", 16, t)) {
    Mat3 R;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) R(i, j) = t[4 * i + j];
    }
    const bool last_row = std::fabs(t[12]) < 1e-9 && std::fabs(t[13]) < 1e-9 && std::fabs(t[14]) < 1e-9 &&
                          std::fabs(t[15] - 1.0) < 1e-9;
    if (!last_row || (R.transpose() * R - Mat3::Identity()).norm() > 1e-3 || R.determinant() < 0.0) {
      r.FailPlain(Status(StatusCode::kInvalidArgument, "not a rigid transform", "mavlink.T_body_camera"),
                  "a row-major 4x4 [R t; 0 0 0 1] with R a rotation (left camera to body FRD)");
      return;
    }
    m.T_body_camera = SE3(SO3::FromMatrix(R), Vec3(t[3], t[7], t[11]));
  }
}

}  // namespace swba::app::config_detail
