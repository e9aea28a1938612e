#include "clients/cli/client_common.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <system_error>

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"

namespace lightbone::cli {

std::string CodeName(grpc::StatusCode code) {
  return absl::StatusCodeToString(static_cast<absl::StatusCode>(code));
}

std::string Describe(const grpc::Status& status) {
  return absl::StrCat(CodeName(status.error_code()), ": ", status.error_message());
}

int Fail(const std::string& message) {
  std::fprintf(stderr, "lightbone: error: %s\n", message.c_str());
  return 1;
}

int Fail(const grpc::Status& status, const std::string& what) {
  return Fail(absl::StrCat(what, ": ", Describe(status)));
}

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream data;
  data << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("cannot read ", path));
  return data.str();
}

absl::Status WriteFile(const std::string& path, const std::string& data) {
  errno = 0;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(data.data(), static_cast<std::streamsize>(data.size()));
  out.close();
  if (!out) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot write ", path, errno != 0 ? ": " : "", errno != 0 ? std::strerror(errno) : ""));
  }
  return absl::OkStatus();
}

absl::Status PrepareOutput(const std::string& path) {
  if (path.empty()) return absl::OkStatus();
  namespace fs = std::filesystem;
  const fs::path p(path);
  std::error_code ec;
  if (p.has_parent_path()) {
    fs::create_directories(p.parent_path(), ec);
    if (ec) {
      return absl::PermissionDeniedError(
          absl::StrCat("cannot create the folder of ", path, ": ", ec.message()));
    }
  }
  if (fs::is_directory(p, ec)) return absl::InvalidArgumentError(absl::StrCat(path, " is a folder"));
  const bool existed = fs::exists(p, ec);
  errno = 0;
  std::ofstream probe(path, std::ios::binary | std::ios::app);
  if (!probe) {
    return absl::PermissionDeniedError(
        absl::StrCat("cannot write ", path, errno != 0 ? ": " : "", errno != 0 ? std::strerror(errno) : ""));
  }
  probe.close();
  if (!existed) fs::remove(p, ec);
  return absl::OkStatus();
}

std::shared_ptr<grpc::Channel> Channel(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(kMaxMessageBytes);
  args.SetMaxSendMessageSize(kMaxMessageBytes);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

std::unique_ptr<grpc::ClientContext> CallContext(const Globals& globals, double default_seconds) {
  auto ctx = std::make_unique<grpc::ClientContext>();
  const double seconds = globals.timeout > 0 ? globals.timeout : default_seconds;
  ctx->set_deadline(std::chrono::system_clock::now() +
                    std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000)));
  return ctx;
}

std::string ServiceAddress(const Globals& globals, const std::string& explicit_address,
                           int offset) {
  if (!explicit_address.empty()) return explicit_address;
  const std::string& gw = globals.gateway;
  const size_t colon = gw.rfind(':');
  int port = 0;
  if (colon == std::string::npos || !absl::SimpleAtoi(gw.substr(colon + 1), &port)) {
    return gw;  // no port to offset: let the connection attempt name the problem
  }
  return absl::StrCat(gw.substr(0, colon), ":", port + offset);
}

}  // namespace lightbone::cli
