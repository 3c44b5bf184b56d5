#pragma once
/// \file Filling the database: scan files processed in parallel and stored by one
/// writer (ingest_scans), and a synthetic population synthesised, scanned in memory,
/// processed and stored in one streaming pass (populate).
///
///     Database db = open_store("survey.sartor", {.create = true});
///     IngestSummary s = ingest_scans(db, collect_scan_files({"scans/"}),
///                                    [](const Points& p, const std::string& name) {
///                                      return process_scan(p, {}, name);
///                                    });
///
/// Both are idempotent: a scan already stored (same content hash) or a synthetic
/// subject already present is skipped; a scan that fails is recorded with its
/// reason and the batch goes on.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "db/database.h"
#include "db/mesh_codec.h"
#include "modeling/core/types.h"
#include "modeling/scan/process_scan.h"

namespace sartor::db {

/// From a scan's points (file units and axes) and a name for messages to the
/// feature model, measurements and mesh: process_scan, or a stand-in in tests.
/// Throws for a scan it cannot process; the message is recorded.
using ScanProcessor =
    std::function<modeling::ScanResult(const modeling::Points& points, const std::string& name)>;

/// What happened to one scan or body.
struct IngestEvent {
  enum class Status { stored, skipped, failed };
  std::string name{};               ///< file name, or the synthetic subject's id
  Status status = Status::stored;
  std::string message{};            ///< why it was skipped or failed
  std::int64_t subject_id = 0;    ///< the stored (or already present) subject, 0 if none
  std::size_t mesh_bytes = 0;     ///< compressed mesh of a stored body
  bool recorded = false;          ///< a failure written to the scans table
};

/// Totals of a run.
struct IngestSummary {
  std::size_t stored = 0, skipped = 0, failed = 0;
  /// populate: failed people replaced by others of the same sex from the
  /// seed's reserve (a tenth of the count, at least 4 per sex)
  std::size_t replaced = 0;
  std::vector<IngestEvent> failures{};  ///< every failed item, in completion order
  std::size_t mesh_bytes = 0;         ///< compressed meshes of the stored bodies
  double seconds = 0;                 ///< wall time
};

/// Options of ingest_scans.
struct IngestOptions {
  unsigned jobs = 0;               ///< worker threads; 0: one per hardware thread
  std::string sex = "unknown";     ///< recorded for every subject: female, male, unknown
  std::optional<double> age{};       ///< recorded for every subject, years
  /// External id of the subject: only with a single scan; "" uses the file stem (with
  /// the content hash's first 8 digits appended when the stem is already taken).
  std::string subject{};
  std::string pipeline_version = "process_scan";  ///< recorded with each scan
  PositionCodecOptions mesh{};       ///< mesh compression
  /// Called on the calling (writer) thread after each scan, for progress.
  std::function<void(const IngestEvent&)> on_event{};
};

/// \brief The scan files named by `inputs`: files as given, folders expanded to
/// their files with a scan extension (.ply .obj .stl .xyz .asc .txt .pts .csv .drc
/// .glb, any case), sorted, not recursive.
/// \throw InvalidInputError naming an input that does not exist, or when none is found.
std::vector<std::filesystem::path> collect_scan_files(const std::vector<std::string>& inputs);

/// \brief Read, hash, process and store scans: workers read and process in parallel,
/// the calling thread writes each body in its own transaction.
/// \throw InvalidInputError for bad options (a subject id with several scans, an
/// unknown sex); IoError when the database itself fails (not for a bad scan).
IngestSummary ingest_scans(Database& db, const std::vector<std::filesystem::path>& files,
                           const ScanProcessor& processor, const IngestOptions& opts = {});

/// Options of populate.
struct PopulateOptions {
  int count = 2000;              ///< people to add
  std::uint64_t seed = 1;        ///< seeds sampling, posture and scans
  std::string sex = "both";      ///< female, male or both (alternating, women first)
  std::size_t points = 200'000;  ///< simulated scan points per body
  unsigned jobs = 0;             ///< worker threads; 0: one per hardware thread
  /// Store the synthesised model itself (measured) instead of scanning it and
  /// processing the scan.
  bool direct = false;
  ScanProcessor processor{};       ///< the scan path's processor (required unless direct)
  std::string pipeline_version = "process_scan";  ///< recorded with each scan
  PositionCodecOptions mesh{};     ///< mesh compression
  std::function<void(const IngestEvent&)> on_event{};  ///< as IngestOptions::on_event
};

/// \brief Sample people from the builtin ANSUR II summary (per sex), synthesise each
/// body, and either store it directly or scan it in memory (simulate_scan), process
/// the scan and store the result; a bounded queue between workers and the writer.
/// Subjects are "synth-<sex>-<seed>-<index>", so a re-run with the same seed skips
/// the ones already stored.
/// \throw InvalidInputError for bad options; IoError when the database fails.
IngestSummary populate(Database& db, const PopulateOptions& opts);

}  // namespace sartor::db
