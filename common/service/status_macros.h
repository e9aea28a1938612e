// File: status_macros.h
//
// LB_RETURN_IF_ERROR / LB_ASSIGN_OR_RETURN: the early-return helpers abseil 20220623 lacks.
#ifndef LIGHTBONE_COMMON_SERVICE_STATUS_MACROS_H_
#define LIGHTBONE_COMMON_SERVICE_STATUS_MACROS_H_

#include "absl/status/status.h"
#include "absl/status/statusor.h"

#define LB_STATUS_CONCAT_INNER_(a, b) a##b
#define LB_STATUS_CONCAT_(a, b) LB_STATUS_CONCAT_INNER_(a, b)

// Returns from the enclosing function when `expr` (an absl::Status) is not OK.
#define LB_RETURN_IF_ERROR(expr)                  \
  do {                                            \
    ::absl::Status lb_status_ = (expr);           \
    if (!lb_status_.ok()) return lb_status_;      \
  } while (0)

// `lhs = value of expr` when `expr` (an absl::StatusOr<T>) holds a value; otherwise returns
// its status from the enclosing function. `lhs` may be a declaration: `auto x`.
#define LB_ASSIGN_OR_RETURN(lhs, expr) \
  LB_ASSIGN_OR_RETURN_IMPL_(LB_STATUS_CONCAT_(lb_statusor_, __LINE__), lhs, expr)

#define LB_ASSIGN_OR_RETURN_IMPL_(statusor, lhs, expr) \
  auto statusor = (expr);                              \
  if (!statusor.ok()) return statusor.status();        \
  lhs = std::move(statusor).value()

#endif  // LIGHTBONE_COMMON_SERVICE_STATUS_MACROS_H_
