// `uwbctl positions watch|history`: live positions (reconnecting) and the stored history.
#include <csignal>
#include <iostream>

#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct PositionArgs {
  ApiCliOptions api;
  std::vector<uint64_t> tags;
  uint64_t tag = 0;
  int64_t start_ns = 0, end_ns = 0;
  uint32_t limit = 0;
  uint64_t count = 0;  // watch: stop after this many updates (0 = until Ctrl-C)
};

std::atomic<bool> g_interrupted{false};

}  // namespace

void AddPositionsCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<PositionArgs>();
  CLI::App* cmd = app.add_subcommand("positions", "Live and historical tag positions");
  cmd->require_subcommand(1);

  CLI::App* watch = cmd->add_subcommand("watch", "Print live position updates (reconnects automatically)");
  AddApiFlags(watch, &args->api);
  watch->add_option("--tag", args->tags, "only these tag ids (repeatable; 0x hex or decimal)")->transform(BoardIdArg());
  watch->add_option("--count", args->count, "stop after N updates");
  watch->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    std::signal(SIGINT, [](int) { g_interrupted = true; });
    client::WatchOptions wo;
    wo.tag_ids = args->tags;
    std::mutex mu;
    std::condition_variable cv;
    uint64_t seen = 0;
    grpc::Status last;
    const bool json = args->api.json;
    client::PositionWatch w(
        *c, wo,
        [&](const api::PositionUpdate& u) {
          std::lock_guard<std::mutex> lock(mu);
          if (json) {
            PrintJson(u);
          } else {
            const auto& p = u.server().position();
            std::cout << BoardIdText(u.tag_id()) << "  t=" << u.t_ns() << "  server=" << FormatNumber(p.x_m()) << ","
                      << FormatNumber(p.y_m()) << "," << FormatNumber(p.z_m())
                      << "  discrepancy_m=" << FormatNumber(u.discrepancy_m()) << std::endl;
          }
          ++seen;
          cv.notify_all();
        },
        [&](const grpc::Status& st) {
          std::lock_guard<std::mutex> lock(mu);
          last = st;
          if (!st.ok()) std::cerr << "uwbctl: stream ended (" << st.error_message() << "), reconnecting\n";
          cv.notify_all();
        });
    std::unique_lock<std::mutex> lock(mu);
    while (!g_interrupted && w.running() && (args->count == 0 || seen < args->count)) {
      cv.wait_for(lock, std::chrono::milliseconds(200));
    }
    const bool stopped_by_server = !w.running();
    lock.unlock();
    w.Stop();
    if (stopped_by_server) *exit_code = ReportStatus("positions watch", last);
  });

  CLI::App* history = cmd->add_subcommand("history", "Stored positions of one tag");
  AddApiFlags(history, &args->api);
  history->add_option("tag", args->tag, "tag id (0x hex or decimal)")->required()->transform(BoardIdArg());
  history->add_option("--start-ns", args->start_ns, "from (ns since the epoch, inclusive)");
  history->add_option("--end-ns", args->end_ns, "to (exclusive; default now)");
  history->add_option("--limit", args->limit, "at most N samples (default 1000)");
  history->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::ListPositionHistoryRequest req;
    req.set_tag_id(args->tag);
    req.set_start_ns(args->start_ns);
    req.set_end_ns(args->end_ns);
    req.set_limit(args->limit);
    auto ctx = c->NewContext();
    api::ListPositionHistoryResponse res;
    if ((*exit_code = ReportStatus("positions history", c->positions().ListPositionHistory(ctx.get(), req, &res))) !=
        0) {
      return;
    }
    if (args->api.json) return PrintJson(res);
    std::vector<std::vector<std::string>> rows;
    for (const auto& p : res.positions()) {
      rows.push_back({std::to_string(p.t_ns()), p.source() == api::POSITION_SOURCE_TAG ? "tag" : "server",
                      FormatNumber(p.position().x_m()), FormatNumber(p.position().y_m()),
                      FormatNumber(p.position().z_m())});
    }
    PrintTable({"T_NS", "SOURCE", "X_M", "Y_M", "Z_M"}, rows);
  });
}

}  // namespace uwb
