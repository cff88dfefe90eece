// One navigation session as the service runs it: decodes SensorBatches,
// drives a core::Navigator, resolves door observations against the indoor
// map, and answers each batch with a BatchUpdate.
//
// The server, the offline replay and ReprocessSession all run batches through
// this class, so the same batches give the same track wherever they run.
// Deterministic: the same open parameters and batches give the same updates
// (door images too, as long as the OCR is deterministic).
//
// Sequence numbers are the caller's business (the server checks them against
// storage); Apply() only sees batches to apply. Not thread-safe.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/map/indoor_map.h"
#include "core/navigator.h"
#include "core/status.h"
#include "proto/wire/batch_codec.h"
#include "seamnav/v1/navigation.pb.h"

namespace seamnav::session {

// Text read from a door image, candidates best first, confidence in [0, 1].
struct ReadText {
  std::string text;
  double confidence = 0.0;
};
using DoorReader = std::function<core::StatusOr<std::vector<ReadText>>(std::string_view image)>;

struct SessionParams {
  core::NavigatorOptions navigator;  // defaults with the session's overrides applied
  wire::DecodeLimits limits;
  std::optional<core::StartPose> start;
  std::optional<std::string> building_id;  // door lookup hint
  // What the device learned in earlier sessions.
  std::optional<std::string> mag_calibration;  // core::calib::MagCalibration::Export()
  std::optional<double> step_length_m;
  double step_length_confidence = 0.0;
  // The indoor map for door observations (may be null) and the image reader
  // (may be empty: images are then answered "no OCR available").
  std::shared_ptr<const core::map::IndoorMap> map;
  DoorReader door_reader;
  // Horizontal accuracy of a door start, m (1 sigma).
  double door_start_accuracy_m = 1.5;
  // Also called with every navigator update (evaluation tools want the
  // core's own types); may be empty. Must not call Apply (of any engine).
  std::function<void(const core::NavUpdate&)> on_update;
};

// The navigator's start at a door: the map's start pose (position, level,
// heading along the corridor) with a 1-sigma horizontal accuracy, m.
core::StartPose DoorStartPose(const core::map::StartPose& pose, double accuracy_m);

// Builds SessionParams::navigator etc. from an OpenSession request and the
// server's defaults; INVALID_ARGUMENT names the field.
core::Status ParamsFromOpen(const v1::OpenSession& open, SessionParams* params);

// An identifier a client chooses (device, building): 1..128 bytes, and none
// of what would let it forge log lines or hide text: control characters
// (newlines, NUL, ESC) and the Unicode bidirectional overrides and isolates.
// INVALID_ARGUMENT names `field` and the byte.
core::Status CheckIdentifier(std::string_view value, const std::string& field);

class SessionEngine {
 public:
  static core::StatusOr<std::unique_ptr<SessionEngine>> Create(SessionParams params);

  // Snapshots, so a session is rebuilt from its last snapshot and the batches
  // after it instead of all of them. SaveState: the engine's whole state (the
  // navigator's, core::Navigator::SaveState, the decoder's, the latest point,
  // whether the walk ended). Restore: Create(params), then that state; params
  // must be the session's own (the same navigator options, limits, map,
  // stored calibration and step length as at its creation), and the batches
  // after the snapshot then give exactly the updates they gave the original.
  // Errors: DATA_LOSS for a truncated or corrupt snapshot; FAILED_PRECONDITION
  // for one of another format version or other parameters (named), or whose
  // floor plan is no longer in params.map: replay the stored batches instead.
  std::string SaveState() const;
  static core::StatusOr<std::unique_ptr<SessionEngine>> Restore(SessionParams params,
                                                                std::string_view state);

  // Applies one batch and fills *update (sequence, points, latest, evidence,
  // samples, doors). A batch-level problem returns INVALID_ARGUMENT (or
  // FAILED_PRECONDITION after the end of the walk) and changes nothing.
  core::Status Apply(const v1::SensorBatch& batch, v1::BatchUpdate* update);

  bool ended() const { return ended_; }
  const core::Navigator& navigator() const { return *navigator_; }
  // The device's state to keep for its next session.
  std::optional<std::string> ExportMagCalibration() const;
  double step_length_m() const { return navigator_->step_length_m(); }
  double step_length_confidence() const { return navigator_->step_length_confidence(); }
  int64_t last_t_ns() const { return last_t_ns_; }

 private:
  explicit SessionEngine(SessionParams params);
  void ResolveDoor(const v1::DoorObservation& door, v1::DoorMatch* match);
  void Feed(const wire::Sample& s);
  core::Status LoadState(std::string_view state);

  SessionParams params_;
  std::unique_ptr<core::Navigator> navigator_;
  wire::BatchDecoder decoder_;
  v1::TrackPoint latest_;
  bool have_latest_ = false;
  bool ended_ = false;
  int64_t last_t_ns_ = 0;
};

}  // namespace seamnav::session
