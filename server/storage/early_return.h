// Early returns for core::Status and core::StatusOr inside the storage
// implementations (tables.cc, postgres_tables.cc): the error annotated with
// its context (storage::Annotate). Private to server/storage; never include
// it from a header.
#pragma once

#include <utility>

#include "server/storage/sqlite.h"  // Annotate

#define STORAGE_CONCAT_INNER(a, b) a##b
#define STORAGE_CONCAT(a, b) STORAGE_CONCAT_INNER(a, b)
#define STORAGE_RETURN_IF_ERROR(expr, context)                       \
  do {                                                               \
    ::seamnav::core::Status storage_status_ = (expr);                \
    if (!storage_status_.ok()) {                                     \
      return ::seamnav::storage::Annotate(storage_status_, context); \
    }                                                                \
  } while (0)
#define STORAGE_ASSIGN_OR_RETURN_IMPL(result, lhs, expr, context)                  \
  auto result = (expr);                                                            \
  if (!result.ok()) return ::seamnav::storage::Annotate(result.status(), context); \
  lhs = std::move(result).value()
#define STORAGE_ASSIGN_OR_RETURN(lhs, expr, context) \
  STORAGE_ASSIGN_OR_RETURN_IMPL(STORAGE_CONCAT(storage_result_, __LINE__), lhs, expr, context)
