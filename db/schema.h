#pragma once
/// \file The body database's schema: its migrations (SQL kept here as C++ strings,
/// see schema/README.md) and opening a database at the newest schema.
///
///     Database db = open_store("survey.sartor", {.create = true});
///     // tables subjects, scans, feature_models, measurements, topologies, meshes,
///     // surrogates; view measurements_wide

#include <filesystem>
#include <string>
#include <vector>

#include "db/database.h"

namespace sartor::db {

/// The body database's migrations, oldest first.
const std::vector<Migration>& body_migrations();

/// \brief SQL that (re)creates the view measurements_wide: one row per subject
/// (subject_id, external_id, sex, age) and one column per catalogue measurement,
/// NULL where the body has none.
std::string wide_view_sql();

/// \brief Open a body database: migrate it to the newest schema (writable
/// connections), store the builtin template connectivity once and refresh the
/// wide view from the builtin catalogue.
/// \throw IoError naming the file when it is not a sartor database, is newer than
/// this sartor, or (read-only) still needs a migration.
Database open_store(const std::filesystem::path& path, const OpenOptions& opts = {});

}  // namespace sartor::db
