#include "session/session_engine.h"

#include <algorithm>
#include <cmath>

#include "core/state_archive.h"
#include "proto/wire/convert.h"

namespace seamnav::session {

using wire::ApplyOverrides;
using wire::DecodedBatch;
using wire::FromProto;
using wire::Sample;
using wire::SampleTimeNs;
using wire::ToEvidence;
using wire::ToTrackPoint;

core::Status CheckIdentifier(std::string_view value, const std::string& field) {
  if (value.empty() || value.size() > 128) {
    return core::InvalidArgument(field + " must be 1..128 bytes, got " +
                                 std::to_string(value.size()));
  }
  for (size_t i = 0; i < value.size(); ++i) {
    const auto c = static_cast<unsigned char>(value[i]);
    if (c < 0x20 || c == 0x7f) {
      return core::InvalidArgument(field + ": control character 0x" +
                                   std::string(1, "0123456789abcdef"[c >> 4]) +
                                   std::string(1, "0123456789abcdef"[c & 0xf]) + " at byte " +
                                   std::to_string(i) + " is not allowed");
    }
    // U+202A..U+202E (E2 80 AA..AE) and U+2066..U+2069 (E2 81 A6..A9).
    if (c == 0xe2 && i + 2 < value.size()) {
      const auto b1 = static_cast<unsigned char>(value[i + 1]);
      const auto b2 = static_cast<unsigned char>(value[i + 2]);
      if ((b1 == 0x80 && b2 >= 0xaa && b2 <= 0xae) || (b1 == 0x81 && b2 >= 0xa6 && b2 <= 0xa9)) {
        return core::InvalidArgument(field + ": a bidirectional text control at byte " +
                                     std::to_string(i) + " is not allowed");
      }
    }
  }
  return core::Status::Ok();
}

core::Status ParamsFromOpen(const v1::OpenSession& open, SessionParams* params) {
  if (auto s = CheckIdentifier(open.device_id(), "open.device_id"); !s.ok()) return s;
  if (open.has_building_id()) {
    if (auto s = CheckIdentifier(open.building_id(), "open.building_id"); !s.ok()) return s;
  }
  if (auto s = ApplyOverrides(open.options(), &params->navigator); !s.ok()) return s;
  if (open.has_start()) {
    auto start = FromProto(open.start());
    if (!start.ok()) return start.status();
    params->start = *start;
  }
  if (open.has_building_id()) params->building_id = open.building_id();
  return core::Status::Ok();
}

SessionEngine::SessionEngine(SessionParams params)
    : params_(std::move(params)), decoder_(params_.limits) {}

core::StatusOr<std::unique_ptr<SessionEngine>> SessionEngine::Create(SessionParams params) {
  if (auto s = params.limits.Validate(); !s.ok()) return s;
  auto nav = core::Navigator::Create(params.navigator);
  if (!nav.ok()) return nav.status();
  std::unique_ptr<SessionEngine> e(new SessionEngine(std::move(params)));
  e->navigator_ = std::make_unique<core::Navigator>(std::move(*nav));
  auto& p = e->params_;
  if (p.mag_calibration) {
    auto cal = core::calib::MagCalibration::Import(*p.mag_calibration);
    if (!cal.ok()) {
      return core::InvalidArgument("stored magnetometer calibration: " + cal.status().message());
    }
    e->navigator_->SetMagCalibration(*cal);
  }
  if (p.step_length_m) {
    e->navigator_->SetLearnedStepLength(*p.step_length_m, p.step_length_confidence);
  }
  // Floor plans of the map, for map matching from the first anchor on.
  e->navigator_->SetIndoorMap(p.map);
  if (p.start) e->navigator_->SetStart(*p.start);
  return e;
}

std::optional<std::string> SessionEngine::ExportMagCalibration() const {
  const auto& cal = navigator_->mag_calibration();
  if (!cal) return std::nullopt;
  return cal->Export();
}

void SessionEngine::Feed(const Sample& s) {
  std::visit([this](const auto& v) { navigator_->Add(v); }, s);
  last_t_ns_ = std::max(last_t_ns_, SampleTimeNs(s));
}

core::StartPose DoorStartPose(const core::map::StartPose& pose, double accuracy_m) {
  core::StartPose s;
  s.lat_deg = pose.geodetic.lat_deg;
  s.lon_deg = pose.geodetic.lon_deg;
  s.alt_m = pose.geodetic.alt_m;
  s.floor = pose.level;
  s.heading_deg = pose.heading_deg;
  s.accuracy_m = accuracy_m;
  s.indoors = true;  // a door number on an indoor map
  return s;
}

void SessionEngine::ResolveDoor(const v1::DoorObservation& door, v1::DoorMatch* match) {
  match->set_t_ns(door.t_ns());
  match->set_applied(false);
  std::vector<ReadText> texts;
  if (door.observation_case() == v1::DoorObservation::kText) {
    texts.push_back({door.text(), 1.0});
  } else if (!params_.door_reader) {
    match->set_message("door image: this server has no OCR");
    return;
  } else {
    auto read = params_.door_reader(door.image());
    if (!read.ok()) {
      match->set_message("door image: " + read.status().message());
      return;
    }
    texts = std::move(*read);
    if (texts.empty()) {
      match->set_message("door image: no text found");
      return;
    }
  }
  if (!params_.map) {
    match->set_read_text(texts.front().text);
    match->set_ocr_confidence(texts.front().confidence);
    match->set_message("no indoor map loaded");
    return;
  }
  core::map::DoorQuery query;
  if (door.has_building_id()) {
    query.building_id = door.building_id();
  } else if (params_.building_id) {
    query.building_id = params_.building_id;
  }
  if (door.has_floor()) query.level = door.floor();

  // The best door over all read texts; the first text that gives a
  // confident, unambiguous start wins.
  std::string why = "no door matched";
  for (const auto& t : texts) {
    query.text = t.text;
    auto candidates = params_.map->FindDoors(query);
    if (!candidates.ok() || candidates->empty()) continue;
    const auto& best = candidates->front();
    auto start = params_.map->StartPoseFromText(query);
    match->set_read_text(t.text);
    match->set_ocr_confidence(t.confidence);
    match->set_building_id(best.building->id);
    match->set_door_id(best.door->id);
    match->set_door_text(best.door->text);
    match->set_score(best.score);
    if (!start.ok()) {
      why = start.status().message();
      match->set_message(why);
      continue;
    }
    navigator_->SetStart(DoorStartPose(*start, params_.door_start_accuracy_m));
    match->set_applied(true);
    if (candidates->size() > 1) {
      const auto& second = (*candidates)[1];
      match->set_message("runner-up " + second.door->text + " (" + second.building->id +
                         ") score " + std::to_string(second.score));
    } else {
      match->clear_message();
    }
    return;
  }
  if (match->read_text().empty()) {
    match->set_read_text(texts.front().text);
    match->set_ocr_confidence(texts.front().confidence);
  }
  match->set_message(why);
}

core::Status SessionEngine::Apply(const v1::SensorBatch& batch, v1::BatchUpdate* update) {
  if (ended_) {
    return core::FailedPrecondition("the walk ended (end_of_walk) at an earlier batch");
  }
  // Per-thread scratch rather than members: a decoded batch is tens of KiB
  // and a server holds thousands of sessions, each idle between batches.
  // Apply does not re-enter itself (on_update must not call Apply).
  thread_local DecodedBatch decoded;
  thread_local std::vector<core::NavUpdate> updates;
  if (auto s = decoder_.Decode(batch, &decoded); !s.ok()) return s;
  std::vector<std::pair<int64_t, core::StartPose>> anchors;
  for (int i = 0; i < batch.anchors_size(); ++i) {
    auto pose = FromProto(batch.anchors(i).fix(), "anchors[" + std::to_string(i) + "].fix");
    if (!pose.ok()) return pose.status();
    anchors.emplace_back(batch.anchors(i).t_ns(), *pose);
  }
  std::stable_sort(anchors.begin(), anchors.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  update->set_sequence(batch.sequence());

  // Door observations take effect at their time, between the samples.
  std::vector<int> door_order(static_cast<size_t>(batch.doors_size()));
  for (size_t i = 0; i < door_order.size(); ++i) door_order[i] = static_cast<int>(i);
  std::stable_sort(door_order.begin(), door_order.end(),
                   [&](int a, int b) { return batch.doors(a).t_ns() < batch.doors(b).t_ns(); });
  size_t next_door = 0;
  size_t next_anchor = 0;
  auto doors_before = [&](int64_t t_ns) {
    while (next_anchor < anchors.size() && anchors[next_anchor].first <= t_ns) {
      navigator_->SetStart(anchors[next_anchor].second);
      ++next_anchor;
    }
    while (next_door < door_order.size() && batch.doors(door_order[next_door]).t_ns() <= t_ns) {
      ResolveDoor(batch.doors(door_order[next_door]), update->add_doors());
      ++next_door;
    }
  };
  for (const auto& s : decoded.samples) {
    doors_before(SampleTimeNs(s));
    Feed(s);
  }
  doors_before(INT64_MAX);

  if (batch.end_of_walk()) {
    if (auto fix = decoder_.FlushNmea(last_t_ns_)) Feed(*fix);
    navigator_->Flush(last_t_ns_);
    ended_ = true;
  }

  updates.clear();
  navigator_->TakeUpdates(&updates);
  for (const auto& u : updates) {
    ToTrackPoint(u, update->add_points());
    if (params_.on_update) params_.on_update(u);
  }
  if (!updates.empty()) {
    latest_ = update->points(update->points_size() - 1);
    have_latest_ = true;
    ToEvidence(updates.back().decision, update->mutable_evidence());
  }
  if (have_latest_) *update->mutable_latest() = latest_;
  const int32_t total = static_cast<int32_t>(decoded.samples.size());
  update->mutable_samples()->set_applied(total);
  update->mutable_samples()->set_dropped(decoded.dropped);
  for (auto& r : decoded.drop_reasons) update->add_drop_reasons(std::move(r));
  return core::Status::Ok();
}

namespace {

// "SSES", little-endian.
constexpr uint32_t kEngineStateMagic = 0x53455353;
// Bump when the engine's or the decoder's member list changes (the
// navigator's snapshot inside has its own version).
constexpr uint32_t kEngineStateVersion = 1;

// What of the parameters shapes the engine beyond its creation: the decoder's
// limits and the door lookup (the navigator checks its own options and map).
uint64_t ParamsFingerprint(const SessionParams& p) {
  core::StateWriter w;
  w(p.limits, p.building_id, p.door_start_accuracy_m);
  return core::Fnv1a64(w.bytes());
}

}  // namespace

std::string SessionEngine::SaveState() const {
  core::StateWriter w;
  w(kEngineStateMagic, kEngineStateVersion, ParamsFingerprint(params_));
  w(navigator_->SaveState());
  w.Section("SessionEngine");
  const_cast<wire::BatchDecoder&>(decoder_).VisitState(w);
  w(latest_.SerializeAsString(), have_latest_, ended_, last_t_ns_);
  w(core::Fnv1a64(w.bytes()));  // checked before anything is loaded
  return w.Take();
}

core::Status SessionEngine::LoadState(std::string_view state) {
  core::StateReader r(state);
  uint32_t magic = 0, version = 0;
  uint64_t fingerprint = 0;
  r(magic, version, fingerprint);
  if (!r.ok()) return r.status();
  if (magic != kEngineStateMagic) {
    return core::Status(core::StatusCode::kDataLoss, "snapshot: not a session snapshot");
  }
  if (version != kEngineStateVersion) {
    return core::FailedPrecondition("snapshot: session format version " + std::to_string(version) +
                                    ", this build reads version " +
                                    std::to_string(kEngineStateVersion));
  }
  const std::string_view body = state.substr(0, state.size() - sizeof(uint64_t));
  uint64_t checksum = 0;
  core::StateReader tail(state.substr(body.size()));
  tail(checksum);
  if (state.size() < 2 * sizeof(uint64_t) + 2 * sizeof(uint32_t) ||
      checksum != core::Fnv1a64(body)) {
    return core::Status(core::StatusCode::kDataLoss, "snapshot: checksum mismatch over " +
                                                         std::to_string(body.size()) +
                                                         " bytes (truncated or corrupt)");
  }
  r = core::StateReader(body);
  r(magic, version, fingerprint);
  if (fingerprint != ParamsFingerprint(params_)) {
    return core::FailedPrecondition(
        "snapshot: taken with other session parameters (limits, building_id or "
        "door_start_accuracy_m)");
  }
  std::string navigator;
  r(navigator);
  r.Section("SessionEngine");
  wire::BatchDecoder decoder = decoder_;
  decoder.VisitState(r);
  std::string latest;
  bool have_latest = false, ended = false;
  int64_t last_t_ns = 0;
  r(latest, have_latest, ended, last_t_ns);
  if (auto s = r.Finish(); !s.ok()) return s;
  v1::TrackPoint point;
  if (!point.ParseFromString(latest)) {
    return core::Status(core::StatusCode::kDataLoss,
                        "snapshot: the latest track point does not parse");
  }
  if (auto s = navigator_->LoadState(navigator); !s.ok()) return s;
  decoder_ = std::move(decoder);
  latest_ = std::move(point);
  have_latest_ = have_latest;
  ended_ = ended;
  last_t_ns_ = last_t_ns;
  return core::Status::Ok();
}

core::StatusOr<std::unique_ptr<SessionEngine>> SessionEngine::Restore(SessionParams params,
                                                                      std::string_view state) {
  auto engine = Create(std::move(params));
  if (!engine.ok()) return engine.status();
  if (auto s = (*engine)->LoadState(state); !s.ok()) return s;
  return engine;
}

}  // namespace seamnav::session
