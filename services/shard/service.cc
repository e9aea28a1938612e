// File: service.cc
//
// Thin gRPC shell: log, call the handler, map the status. The sync API's thread pool
// runs searches concurrently; the index's reader lock lets them share the scan.
#include "services/shard/service.h"

#include <string>

#include "common/service/grpc_status.h"
#include "common/service/server.h"

namespace lightbone::shard {
namespace {
constexpr char kService[] = "lightbone.v1.ShardService";
}  // namespace

using service::RequestLog;
using service::ToGrpcStatus;

grpc::Status ShardServiceImpl::Put(grpc::ServerContext* ctx, const v1::PutRequest* request,
                                   v1::PutResponse* response) {
  RequestLog log(kService, "Put", ctx);
  log.Add("id", request->meta().id().substr(0, kMaxIdBytes));
  log.Add("bytes", static_cast<double>(request->ByteSizeLong()));
  return log.Done(ToGrpcStatus(HandlePut(state_, *request, response)));
}

grpc::Status ShardServiceImpl::Get(grpc::ServerContext* ctx, const v1::GetRequest* request,
                                   v1::GetResponse* response) {
  RequestLog log(kService, "Get", ctx);
  log.Add("id", request->id().substr(0, kMaxIdBytes));
  return log.Done(ToGrpcStatus(HandleGet(state_, *request, response)));
}

grpc::Status ShardServiceImpl::Delete(grpc::ServerContext* ctx, const v1::DeleteRequest* request,
                                      v1::DeleteResponse* response) {
  RequestLog log(kService, "Delete", ctx);
  log.Add("id", request->id().substr(0, kMaxIdBytes));
  return log.Done(ToGrpcStatus(HandleDelete(state_, *request, response)));
}

grpc::Status ShardServiceImpl::Search(grpc::ServerContext* ctx,
                                      const v1::ShardSearchRequest* request,
                                      v1::ShardSearchResponse* response) {
  RequestLog log(kService, "Search", ctx);
  log.Add("k", static_cast<double>(request->k()));
  log.Add("query", request->has_sketch() ? "sketch" : "lfd");
  const grpc::Status status = ToGrpcStatus(HandleSearch(state_, *request, response));
  if (status.ok()) {
    log.Add("scanned", static_cast<double>(response->scanned()));
    log.Add("search_ms", response->search_ms());
  }
  return log.Done(status);
}

grpc::Status ShardServiceImpl::List(grpc::ServerContext* ctx, const v1::ListRequest* request,
                                    v1::ListResponse* response) {
  RequestLog log(kService, "List", ctx);
  const grpc::Status status = ToGrpcStatus(HandleList(state_, *request, response));
  if (status.ok()) log.Add("returned", static_cast<double>(response->models_size()));
  return log.Done(status);
}

grpc::Status ShardServiceImpl::Stats(grpc::ServerContext* ctx, const v1::ShardStatsRequest* request,
                                     v1::ShardStatsResponse* response) {
  RequestLog log(kService, "Stats", ctx);
  return log.Done(ToGrpcStatus(HandleStats(state_, *request, response)));
}

}  // namespace lightbone::shard
