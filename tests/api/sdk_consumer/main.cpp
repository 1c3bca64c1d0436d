// Connects to a port where nothing listens and prints the status: proves the package links and runs.
#include <iostream>

#include "uwb_client/client.h"

int main() {
  uwb::client::ConnectOptions o;
  o.target = "127.0.0.1:1";
  o.token = "uwb_000000000000_0000000000000000000000000000000000000000000000000000000000000000";
  o.timeout = std::chrono::milliseconds(300);
  auto c = uwb::client::Client::Connect(o);
  std::vector<uwb::v1::api::Anchor> anchors;
  const grpc::Status st = c->ListAnchors(&anchors);
  std::cout << (st.error_code() == grpc::StatusCode::UNAVAILABLE ? "UNAVAILABLE" : "unexpected") << "\n";
  return st.error_code() == grpc::StatusCode::UNAVAILABLE ? 0 : 1;
}
