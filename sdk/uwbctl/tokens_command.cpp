// `uwbctl tokens create|list|revoke`: API access tokens (admin token needed).
#include <iostream>

#include "sdk/uwbctl/api_cli.h"

namespace uwb {
namespace {

namespace api = ::uwb::v1::api;

struct TokenArgs {
  ApiCliOptions api;
  std::string name, role = "viewer", id;
};

std::string RoleName(api::TokenRole r) {
  switch (r) {
    case api::TOKEN_ROLE_ADMIN: return "admin";
    case api::TOKEN_ROLE_OPERATOR: return "operator";
    default: return "viewer";
  }
}

}  // namespace

void AddTokensCommand(CLI::App& app, int* exit_code) {
  auto args = std::make_shared<TokenArgs>();
  CLI::App* cmd = app.add_subcommand("tokens", "Create, list and revoke API tokens");
  cmd->require_subcommand(1);

  CLI::App* create = cmd->add_subcommand("create", "Create a token; prints it once");
  AddApiFlags(create, &args->api);
  create->add_option("name", args->name, "what it is for")->required();
  create->add_option("--role", args->role, "viewer|operator|admin")->check(CLI::IsMember({"viewer", "operator", "admin"}));
  create->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::CreateTokenRequest req;
    req.set_name(args->name);
    req.set_role(args->role == "admin"      ? api::TOKEN_ROLE_ADMIN
                 : args->role == "operator" ? api::TOKEN_ROLE_OPERATOR
                                            : api::TOKEN_ROLE_VIEWER);
    auto ctx = c->NewContext();
    api::CreateTokenResponse res;
    if ((*exit_code = ReportStatus("tokens create", c->tokens().CreateToken(ctx.get(), req, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::cout << res.secret() << "\n";
  });

  CLI::App* list = cmd->add_subcommand("list", "List tokens (never their secrets)");
  AddApiFlags(list, &args->api);
  list->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    auto ctx = c->NewContext();
    api::ListTokensResponse res;
    if ((*exit_code = ReportStatus("tokens list", c->tokens().ListTokens(ctx.get(), {}, &res))) != 0) return;
    if (args->api.json) return PrintJson(res);
    std::vector<std::vector<std::string>> rows;
    for (const auto& t : res.tokens()) {
      rows.push_back({t.id(), t.name(), RoleName(t.role()), std::to_string(t.created_at_ms()), t.created_by(),
                      t.last_used_ms() != 0 ? std::to_string(t.last_used_ms()) : "never"});
    }
    PrintTable({"ID", "NAME", "ROLE", "CREATED_MS", "CREATED_BY", "LAST_USED_MS"}, rows);
  });

  CLI::App* revoke = cmd->add_subcommand("revoke", "Revoke a token by id");
  AddApiFlags(revoke, &args->api);
  revoke->add_option("id", args->id, "token id (see tokens list)")->required();
  revoke->callback([args, exit_code] {
    auto c = ConnectClient(args->api, exit_code);
    if (!c) return;
    api::RevokeTokenRequest req;
    req.set_id(args->id);
    auto ctx = c->NewContext();
    google::protobuf::Empty res;
    *exit_code = ReportStatus("tokens revoke", c->tokens().RevokeToken(ctx.get(), req, &res));
  });
}

}  // namespace uwb
