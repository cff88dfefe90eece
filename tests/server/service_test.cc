// The service end to end: a real seamnav-server process, a real SQLite file,
// real gRPC over loopback, the client library; walks from the simulator (and
// an IPIN log when ../shared is present).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <leptonica/allheaders.h>

#include "client/client.h"
#include "client/loadgen.h"
#include "client/remote.h"
#include "client/replay.h"
#include "client/sim_batches.h"
#include "mapformats/floor_plan_geojson.h"
#include "session/session_engine.h"
#include "tests/util/batches.h"
#include "tests/util/server_process.h"
#include "tests/util/test_data.h"
#include "tests/util/track_points.h"

namespace seamnav {
namespace {

using testing::ExpectSameTrack;
using testing::ServerProcess;
using testing::TempDir;

v1::OpenSession OpenFor(const client::SimulatedWalk& walk, const std::string& device) {
  v1::OpenSession open;
  open.set_device_id(device);
  open.set_fresh_device(true);
  *open.mutable_start() = walk.start;
  return open;
}

const client::SimulatedWalk& Walk() {
  static const client::SimulatedWalk walk = [] {
    auto w = client::SimulateWalk("mixed", 7, 1'000'000'000);
    EXPECT_TRUE(w.ok()) << w.status().ToString();
    return *w;
  }();
  return walk;
}

// The same batches through a local engine with the server's defaults.
std::vector<v1::TrackPoint> LocalTrack(const client::SimulatedWalk& walk,
                                       const v1::OpenSession& open) {
  session::SessionParams params;
  EXPECT_TRUE(session::ParamsFromOpen(open, &params).ok());
  auto engine = session::SessionEngine::Create(std::move(params));
  EXPECT_TRUE(engine.ok());
  std::vector<v1::TrackPoint> points;
  for (const auto& b : walk.batches) {
    v1::BatchUpdate u;
    EXPECT_TRUE((*engine)->Apply(b, &u).ok());
    for (const auto& p : u.points()) points.push_back(p);
  }
  return points;
}

// Sends every batch of the walk and closes the stream: one answer per batch,
// in order, none refused; the live points into *live.
void SendWalk(client::SessionStream& stream, const client::SimulatedWalk& walk,
              std::vector<v1::TrackPoint>* live) {
  uint64_t expected_seq = 1;
  stream.set_on_update([&](const v1::BatchUpdate& u) {
    EXPECT_EQ(u.sequence(), expected_seq++);
    EXPECT_FALSE(u.has_problem()) << u.problem().message();
    for (const auto& p : u.points()) live->push_back(p);
  });
  for (const auto& b : walk.batches) ASSERT_TRUE(stream.Send(b).ok());
  ASSERT_TRUE(stream.Close().ok());
  EXPECT_EQ(expected_seq, walk.batches.size() + 1);
}

std::vector<v1::TrackPoint> StoredTrack(const std::string& address, const std::string& session) {
  v1::GetTrackRequest request;
  request.set_session_id(session);
  auto points = client::GetTrack(client::Connect(address), request);
  EXPECT_TRUE(points.ok()) << points.status().ToString();
  return points.ok() ? *points : std::vector<v1::TrackPoint>{};
}

class Service : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir("service");
    db_ = dir_ + "/seamnav.db";
    ASSERT_TRUE(server_.Start(db_, 0, {"--no-ocr"})) << server_.error();
    channel_ = client::Connect(server_.address());
  }

  std::string dir_, db_;
  ServerProcess server_;
  std::shared_ptr<grpc::Channel> channel_;
};

TEST_F(Service, LiveUpdatesAndStoredTrackEqualTheLocalEngine) {
  const auto& walk = Walk();
  const auto open = OpenFor(walk, "phone-a");
  auto stream = client::SessionStream::Open(channel_, open);
  ASSERT_TRUE(stream.ok()) << stream.status().ToString();
  std::vector<v1::TrackPoint> live;
  ASSERT_NO_FATAL_FAILURE(SendWalk(**stream, walk, &live));
  const auto local = LocalTrack(walk, open);
  ASSERT_GT(local.size(), 300u);
  ExpectSameTrack(live, local);
  ExpectSameTrack(StoredTrack(server_.address(), (*stream)->session_id()), local);
}

TEST_F(Service, ClientKilledMidStreamResumesWithoutGapsOrDuplicates) {
  const auto& walk = Walk();
  const auto open = OpenFor(walk, "phone-b");
  std::string session, secret;
  const size_t half = walk.batches.size() / 2;
  {
    auto stream = client::SessionStream::Open(channel_, open);
    ASSERT_TRUE(stream.ok());
    session = (*stream)->session_id();
    secret = (*stream)->resume_secret();
    for (size_t i = 0; i < half; ++i) ASSERT_TRUE((*stream)->Send(walk.batches[i]).ok());
    (*stream)->Abandon();  // unacknowledged batches may or may not have landed
  }
  auto resumed = client::SessionStream::Resume(channel_, session, secret);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  const uint64_t held = (*resumed)->opened().last_sequence();
  EXPECT_LE(held, half);
  EXPECT_GE(held + 8, half);  // at most the in-flight window was lost
  // Resend from the first batch the server does not hold, plus one it holds
  // (a client unsure of its last ack): that one must be a duplicate.
  int duplicates = 0;
  (*resumed)->set_on_update([&](const v1::BatchUpdate& u) { duplicates += u.duplicate(); });
  const size_t from = held > 0 ? held - 1 : 0;
  for (size_t i = from; i < walk.batches.size(); ++i) {
    ASSERT_TRUE((*resumed)->Send(walk.batches[i]).ok());
  }
  ASSERT_TRUE((*resumed)->Close().ok());
  EXPECT_EQ(duplicates, held > 0 ? 1 : 0);
  ExpectSameTrack(StoredTrack(server_.address(), session), LocalTrack(walk, open));
}

TEST_F(Service, ServerKilledMidStreamRestartsAndTheResumedTrackEqualsAnUninterruptedRun) {
  const auto& walk = Walk();
  const auto open = OpenFor(walk, "phone-c");
  client::StreamOptions options;
  options.reconnect_delay = std::chrono::milliseconds(100);
  auto stream = client::SessionStream::Open(channel_, open, options);
  ASSERT_TRUE(stream.ok());
  const size_t cut = walk.batches.size() / 3;
  for (size_t i = 0; i < cut; ++i) ASSERT_TRUE((*stream)->Send(walk.batches[i]).ok());
  const int port = server_.port();
  server_.Kill();  // SIGKILL: no drain, no flush
  ASSERT_TRUE(server_.Start(db_, port, {"--no-ocr"})) << server_.error();
  for (size_t i = cut; i < walk.batches.size(); ++i) {
    ASSERT_TRUE((*stream)->Send(walk.batches[i]).ok()) << "batch " << i;
  }
  ASSERT_TRUE((*stream)->Close().ok());
  EXPECT_GE((*stream)->reconnects(), 1);
  ExpectSameTrack(StoredTrack(server_.address(), (*stream)->session_id()), LocalTrack(walk, open));
}

TEST_F(Service, ReprocessReproducesTheStoredTrackAndExportsParse) {
  const auto& walk = Walk();
  const auto open = OpenFor(walk, "phone-d");
  auto stream = client::SessionStream::Open(channel_, open);
  ASSERT_TRUE(stream.ok());
  for (const auto& b : walk.batches) ASSERT_TRUE((*stream)->Send(b).ok());
  ASSERT_TRUE((*stream)->Close().ok());
  const std::string session = (*stream)->session_id();

  auto tracks = v1::Tracks::NewStub(channel_);
  {
    grpc::ClientContext context;
    v1::ReprocessRequest request;
    request.set_session_id(session);
    request.set_store(true);
    v1::ReprocessResponse response;
    ASSERT_TRUE(tracks->ReprocessSession(&context, request, &response).ok());
    EXPECT_TRUE(response.identical_to_stored());
    EXPECT_EQ(response.max_position_difference_m(), 0.0);
    EXPECT_EQ(response.batches(), static_cast<int64_t>(walk.batches.size()));
    ASSERT_FALSE(response.new_session_id().empty());
    ExpectSameTrack(StoredTrack(server_.address(), response.new_session_id()),
                    StoredTrack(server_.address(), session));
  }
  {
    // Other options give another track (the ladder's pure PDR rung).
    grpc::ClientContext context;
    v1::ReprocessRequest request;
    request.set_session_id(session);
    request.mutable_options()->set_fusion(v1::NavigatorOverrides::FUSION_PDR);
    v1::ReprocessResponse response;
    ASSERT_TRUE(tracks->ReprocessSession(&context, request, &response).ok());
    EXPECT_FALSE(response.identical_to_stored()) << response.ShortDebugString();
  }
  for (auto format : {v1::ExportTrackRequest::FORMAT_GPX, v1::ExportTrackRequest::FORMAT_GEOJSON,
                      v1::ExportTrackRequest::FORMAT_CSV}) {
    grpc::ClientContext context;
    v1::ExportTrackRequest request;
    request.set_session_id(session);
    request.set_format(format);
    v1::ExportTrackResponse response;
    ASSERT_TRUE(tracks->ExportTrack(&context, request, &response).ok());
    EXPECT_GT(response.point_count(), 300);
    const std::string& c = response.content();
    if (format == v1::ExportTrackRequest::FORMAT_GPX) {
      EXPECT_NE(c.find("<gpx"), std::string::npos);
      EXPECT_NE(c.find("version=\"1.1\""), std::string::npos);
      EXPECT_NE(c.find("http://www.topografix.com/GPX/1/1"), std::string::npos);
      EXPECT_NE(c.find("<trkpt"), std::string::npos);
    } else if (format == v1::ExportTrackRequest::FORMAT_GEOJSON) {
      EXPECT_NE(c.find("FeatureCollection"), std::string::npos);
    } else {
      EXPECT_EQ(c.rfind("t_s,east_m,north_m", 0), 0u);
    }
  }
  {
    grpc::ClientContext context;
    v1::ListSessionsRequest request;
    request.set_device_id("phone-d");
    v1::ListSessionsResponse response;
    ASSERT_TRUE(tracks->ListSessions(&context, request, &response).ok());
    ASSERT_EQ(response.sessions_size(), 2);  // the session and its reprocessed copy
  }
}

// ------------------------------------------------------------- bad input

grpc::Status FirstRequestStatus(const std::shared_ptr<grpc::Channel>& channel,
                                const v1::NavigateRequest& first) {
  auto stub = v1::Navigation::NewStub(channel);
  grpc::ClientContext context;
  auto stream = stub->Navigate(&context);
  stream->Write(first);
  stream->WritesDone();
  v1::NavigateResponse r;
  while (stream->Read(&r)) {
  }
  return stream->Finish();
}

TEST(SessionEngine, FusionOverridesChangeTheTrack) {
  const auto& walk = Walk();
  auto open = OpenFor(walk, "x");
  const auto full = LocalTrack(walk, open);
  open.mutable_options()->set_fusion(v1::NavigatorOverrides::FUSION_PDR);
  const auto pdr = LocalTrack(walk, open);
  ASSERT_EQ(full.size(), pdr.size());
  int differ = 0;
  for (size_t i = 0; i < full.size(); ++i)
    differ += full[i].SerializeAsString() != pdr[i].SerializeAsString();
  EXPECT_GT(differ, 100);
}

// Start fixes and in-walk anchors are checked on the way in: a longitude past
// +-180 (a sign or unit mix-up on the phone, say 200 for -160) is refused
// with the field named, not wrapped or passed to the navigator.
TEST(SessionEngine, CoordinatesOutOfRangeAreRefusedByField) {
  auto open_at = [](double lat, double lon) {
    v1::OpenSession open;
    open.set_device_id("x");
    open.mutable_start()->set_lat_deg(lat);
    open.mutable_start()->set_lon_deg(lon);
    return open;
  };
  struct Case {
    double lat, lon;
    const char* field;  // nullptr: accepted
  };
  for (const Case& c : {Case{32.0, 200.0, "start.lon_deg"}, Case{32.0, -200.0, "start.lon_deg"},
                        Case{32.0, 180.5, "start.lon_deg"}, Case{95.0, 118.0, "start.lat_deg"},
                        Case{32.0, 180.0, nullptr}, Case{-90.0, -180.0, nullptr}}) {
    SCOPED_TRACE(std::to_string(c.lat) + ", " + std::to_string(c.lon));
    session::SessionParams params;
    const core::Status s = session::ParamsFromOpen(open_at(c.lat, c.lon), &params);
    if (c.field == nullptr) {
      EXPECT_TRUE(s.ok()) << s.ToString();
      ASSERT_TRUE(params.start.has_value());
      EXPECT_EQ(params.start->lon_deg, c.lon);
      continue;
    }
    EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
    EXPECT_EQ(s.message().rfind(c.field, 0), 0u) << s.message();
    EXPECT_FALSE(params.start.has_value());
  }

  // An anchor in a batch: the batch is refused, naming the anchor.
  session::SessionParams params;
  ASSERT_TRUE(session::ParamsFromOpen(open_at(32.0, 118.8), &params).ok());
  auto engine = session::SessionEngine::Create(std::move(params));
  ASSERT_TRUE(engine.ok()) << engine.status().ToString();
  v1::StartFix fix;
  fix.set_lat_deg(32.0);
  fix.set_lon_deg(200.0);
  wire::BatchBuilder builder;
  builder.AddAnchor(2'000'000'000, fix);
  v1::BatchUpdate update;
  const core::Status s = (*engine)->Apply(builder.Take(1), &update);
  EXPECT_EQ(s.code(), core::StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("anchors[0].fix.lon_deg"), std::string::npos) << s.message();
}

TEST(SessionEngine, NmeaOnlyPhonesAreFusedLikePhonesWithFixes) {
  sim::SimOptions options;
  options.gnss.emit_fix = false;
  auto nmea_only = client::SimulateWalk("outdoor_loop", 3, 1'000'000'000, options);
  ASSERT_TRUE(nmea_only.ok());
  const auto track = LocalTrack(*nmea_only, OpenFor(*nmea_only, "x"));
  int fused = 0;
  for (const auto& p : track) fused += p.source() == v1::POSITION_SOURCE_FUSED;
  EXPECT_GT(fused, static_cast<int>(track.size()) / 2);
}

// `seamnav loadgen` against a real server: open-loop phones over two
// connections, every batch answered, no stream error, no refusal.
TEST_F(Service, LoadGeneratorGetsEveryBatchAnswered) {
  client::LoadgenOptions o;
  o.server = server_.address();
  o.sessions = 20;
  o.connections = 2;
  o.batch_hz = 2.0;
  o.duration_s = 2.0;
  o.ramp_s = 0.5;
  o.server_pid = server_.pid();
  auto r = client::RunLoadgen(o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->sessions_opened, 20);
  EXPECT_EQ(r->open_failures, 0);
  EXPECT_EQ(r->stream_errors, 0);
  EXPECT_EQ(r->problems, 0);
  EXPECT_GT(r->batches_sent, 20 * 2);
  EXPECT_EQ(r->unanswered, 0);
  EXPECT_GT(r->updates_per_s, 0.0);
  EXPECT_GT(r->p99_ms, 0.0);
  EXPECT_GT(r->server_rss_mib, 0.0);
  EXPECT_NE(r->Format().find("sessions opened 20"), std::string::npos) << r->Format();
  // Bad options name the flag.
  o.sessions = 0;
  auto bad = client::RunLoadgen(o);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("--sessions"), std::string::npos);
}

TEST_F(Service, StreamLevelErrorsHavePreciseCodes) {
  v1::NavigateRequest batch_first;
  batch_first.mutable_batch()->set_sequence(1);
  auto s = FirstRequestStatus(channel_, batch_first);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(s.error_message().find("open or resume"), std::string::npos);

  v1::NavigateRequest unknown;
  unknown.mutable_resume()->set_session_id("no-such-session");
  s = FirstRequestStatus(channel_, unknown);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::NOT_FOUND);

  v1::NavigateRequest no_device;
  no_device.mutable_open();
  s = FirstRequestStatus(channel_, no_device);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("device_id"), std::string::npos);

  v1::NavigateRequest bad_start;
  bad_start.mutable_open()->set_device_id("x");
  bad_start.mutable_open()->mutable_start()->set_lat_deg(123);
  s = FirstRequestStatus(channel_, bad_start);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("start.lat_deg"), std::string::npos);

  v1::NavigateRequest bad_lon;
  bad_lon.mutable_open()->set_device_id("x");
  bad_lon.mutable_open()->mutable_start()->set_lat_deg(32.0);
  bad_lon.mutable_open()->mutable_start()->set_lon_deg(200);
  s = FirstRequestStatus(channel_, bad_lon);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(s.error_message().find("start.lon_deg"), std::string::npos) << s.error_message();

  auto maps = v1::Maps::NewStub(channel_);
  grpc::ClientContext context;
  v1::ImportMapRequest request;
  request.set_geojson(R"({"type":"FeatureCollection","features":[{"type":"Feature",
      "geometry":{"type":"Point","coordinates":[118.78,32.02]},
      "properties":{"feature_type":"building","id":"b","levels":[]}}]})");
  v1::ImportMapResponse response;
  s = maps->ImportMap(&context, request, &response);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  // The service still works.
  EXPECT_TRUE(client::CheckHealth(channel_).ok());
}

TEST_F(Service, BadBatchesAreAnsweredAndTheStreamGoesOn) {
  v1::OpenSession open;
  open.set_device_id("phone-e");
  auto stream = client::SessionStream::Open(channel_, open);
  ASSERT_TRUE(stream.ok());
  std::vector<v1::BatchUpdate> updates;
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  const int64_t t0 = 5'000'000'000;
  const auto good = testing::StillSecond;
  // 1: NaN and impossible samples, a malformed NMEA sentence: dropped, counted.
  v1::SensorBatch b1 = good(1, t0);
  b1.mutable_accel_mps2()->set_x(3, std::nanf(""));
  b1.mutable_accel_mps2()->set_z(4, 1e6f);
  auto* g = b1.mutable_gyro_radps();
  g->add_dt_ns(0);
  g->add_x(INFINITY);
  g->add_y(0);
  g->add_z(0);
  auto* n = b1.add_nmea();
  n->set_t_ns(t0);
  n->set_sentence("$GPGGA,garbage*00");
  ASSERT_TRUE((*stream)->Send(b1).ok());
  // 2: parallel arrays of different lengths: the whole batch is refused.
  v1::SensorBatch b2 = good(2, t0 + 1'000'000'000);
  b2.mutable_accel_mps2()->add_x(1.0f);
  ASSERT_TRUE((*stream)->Send(b2).ok());
  // 2 again (not applied the first time), oversized.
  v1::SensorBatch b3 = good(2, t0 + 1'000'000'000);
  for (int i = 0; i < 25'000; ++i) {
    b3.mutable_gyro_radps()->add_dt_ns(1000);
    b3.mutable_gyro_radps()->add_x(0);
    b3.mutable_gyro_radps()->add_y(0);
    b3.mutable_gyro_radps()->add_z(0);
  }
  ASSERT_TRUE((*stream)->Send(b3).ok());
  // 2 once more, with time going backwards: those samples are dropped.
  v1::SensorBatch b4 = good(2, t0 - 10'000'000'000);
  ASSERT_TRUE((*stream)->Send(b4).ok());
  // 5: a gap (3 and 4 missing).
  ASSERT_TRUE((*stream)->Send(good(5, t0 + 3'000'000'000)).ok());
  // 4: a gap of exactly one batch (3 missing).
  ASSERT_TRUE((*stream)->Send(good(4, t0 + 3'000'000'000)).ok());
  // 3: good, applied.
  ASSERT_TRUE((*stream)->Send(good(3, t0 + 2'000'000'000)).ok());
  // 3 again: a duplicate.
  ASSERT_TRUE((*stream)->Send(good(3, t0 + 2'000'000'000)).ok());
  ASSERT_TRUE((*stream)->Close().ok());

  ASSERT_EQ(updates.size(), 8u);
  EXPECT_FALSE(updates[0].has_problem());
  EXPECT_EQ(updates[0].samples().dropped(), 4);  // NaN, 1e6 m/s^2, Inf gyro, bad NMEA
  EXPECT_EQ(updates[0].samples().applied(), 48);
  std::string reasons;
  for (const auto& r : updates[0].drop_reasons()) reasons += r + "\n";
  EXPECT_NE(reasons.find("accel_mps2[3]"), std::string::npos) << reasons;
  EXPECT_NE(reasons.find("gyro_radps[0]"), std::string::npos) << reasons;
  EXPECT_NE(reasons.find("exceeds the limit"), std::string::npos) << reasons;
  EXPECT_NE(reasons.find("nmea[0]: checksum"), std::string::npos) << reasons;

  ASSERT_TRUE(updates[1].has_problem());
  EXPECT_EQ(updates[1].problem().code(), static_cast<int>(grpc::StatusCode::INVALID_ARGUMENT));
  EXPECT_NE(updates[1].problem().message().find("accel_mps2"), std::string::npos);

  ASSERT_TRUE(updates[2].has_problem());
  EXPECT_NE(updates[2].problem().message().find("limit 20000"), std::string::npos)
      << updates[2].problem().message();

  EXPECT_FALSE(updates[3].has_problem());
  EXPECT_EQ(updates[3].samples().dropped(), 50);
  EXPECT_NE(updates[3].drop_reasons(0).find("back in time"), std::string::npos);

  ASSERT_TRUE(updates[4].has_problem());
  EXPECT_EQ(updates[4].problem().code(), static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION));
  EXPECT_NE(updates[4].problem().message().find("expected 3"), std::string::npos);
  ASSERT_TRUE(updates[5].has_problem());
  EXPECT_EQ(updates[5].problem().code(), static_cast<int>(grpc::StatusCode::FAILED_PRECONDITION));
  EXPECT_NE(updates[5].problem().message().find("expected 3"), std::string::npos);

  EXPECT_FALSE(updates[6].has_problem());
  EXPECT_EQ(updates[6].samples().applied(), 50);
  EXPECT_TRUE(updates[7].duplicate());

  auto stored = client::GetTrack(channel_, [&] {
    v1::GetTrackRequest r;
    r.set_session_id((*stream)->session_id());
    return r;
  }());
  ASSERT_TRUE(stored.ok());
  v1::ListSessionsResponse list;
  grpc::ClientContext context;
  v1::ListSessionsRequest lr;
  lr.set_device_id("phone-e");
  ASSERT_TRUE(v1::Tracks::NewStub(channel_)->ListSessions(&context, lr, &list).ok());
  ASSERT_EQ(list.sessions_size(), 1);
  EXPECT_EQ(list.sessions(0).last_sequence(), 3u);
}

TEST_F(Service, DoorTextStartsTheWalkAtTheDoor) {
  v1::OpenSession open;
  open.set_device_id("phone-f");
  open.set_building_id("building-a");
  auto stream = client::SessionStream::Open(channel_, open);
  ASSERT_TRUE(stream.ok());
  std::vector<v1::BatchUpdate> updates;
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  v1::SensorBatch b;
  b.set_sequence(1);
  b.set_t0_ns(1'000'000'000);
  auto* d = b.add_doors();
  d->set_t_ns(1'000'000'000);
  d->set_text("Room 1-03");
  ASSERT_TRUE((*stream)->Send(b).ok());
  ASSERT_TRUE((*stream)->Close().ok());
  ASSERT_EQ(updates.size(), 1u);
  ASSERT_EQ(updates[0].doors_size(), 1);
  const auto& m = updates[0].doors(0);
  EXPECT_TRUE(m.applied()) << m.message();
  EXPECT_EQ(m.door_text(), "103");
  EXPECT_GT(m.score(), 0.8);
}

// A photo of a door sign: Leptonica's built-in font, scaled up, slightly
// rotated, JPEG-encoded (as a phone camera would deliver it).
std::string DoorPhoto(const std::string& text) {
  L_BMF* bmf = bmfCreate(nullptr, 20);
  Pix* canvas = pixCreate(600, 120, 32);
  pixSetAllArbitrary(canvas, 0xF2F0E600);
  l_int32 width = 0, overflow = 0;
  pixSetTextline(canvas, bmf, text.c_str(), 0x19191E00, 24, 70, &width, &overflow);
  bmfDestroy(&bmf);
  BOX* box = boxCreate(0, 0, width + 48, 110);
  Pix* plate = pixClipRectangle(canvas, box, nullptr);
  boxDestroy(&box);
  Pix* big = pixScale(plate, 2.5f, 2.5f);
  Pix* rotated = pixRotate(big, 0.04f, L_ROTATE_AREA_MAP, L_BRING_IN_WHITE, 0, 0);
  l_uint8* data = nullptr;
  size_t size = 0;
  pixWriteMem(&data, &size, rotated, IFF_JFIF_JPEG);
  std::string bytes(reinterpret_cast<const char*>(data), size);
  lept_free(data);
  pixDestroy(&canvas);
  pixDestroy(&plate);
  pixDestroy(&big);
  pixDestroy(&rotated);
  return bytes;
}

TEST(ServiceOcr, DoorPhotoIsReadMatchedAndStartsTheWalk) {
  const std::string dir = TempDir("ocr");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db")) << server.error();
  // The server says at start whether its door OCR is on; off when the engine
  // could not start, in practice for want of Tesseract's language data (the
  // server logs why).
  if (server.banner().find("door OCR: off") != std::string::npos) {
    GTEST_SKIP() << "seamnav-server runs without door OCR (Tesseract's English language data, "
                    "Debian: tesseract-ocr-eng, not found?); see its log. "
                 << server.banner();
  }
  ASSERT_NE(server.banner().find("door OCR: on"), std::string::npos) << server.banner();
  v1::OpenSession open;
  open.set_device_id("phone-ocr");
  open.set_building_id("building-a");
  auto stream = client::SessionStream::Open(client::Connect(server.address()), open);
  ASSERT_TRUE(stream.ok());
  std::vector<v1::BatchUpdate> updates;
  (*stream)->set_on_update([&](const v1::BatchUpdate& u) { updates.push_back(u); });
  v1::SensorBatch b;
  b.set_sequence(1);
  b.set_t0_ns(1'000'000'000);
  auto* d = b.add_doors();
  d->set_t_ns(1'000'000'000);
  d->set_image(DoorPhoto("Room 114"));
  ASSERT_TRUE((*stream)->Send(b).ok());
  ASSERT_TRUE((*stream)->Close().ok());
  ASSERT_EQ(updates.size(), 1u);
  ASSERT_EQ(updates[0].doors_size(), 1);
  const auto& m = updates[0].doors(0);
  EXPECT_TRUE(m.applied()) << m.ShortDebugString();
  EXPECT_EQ(m.door_text(), "114") << m.ShortDebugString();
  EXPECT_GT(m.ocr_confidence(), 0.5);
  EXPECT_GT(m.score(), 0.8);
}

TEST(ServiceDevices, WhatADeviceLearnedIsReusedByItsNextSession) {
  const std::string dir = TempDir("devices");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr"})) << server.error();
  auto channel = client::Connect(server.address());
  auto walk = client::SimulateWalk("outdoor_loop", 5, 1'000'000'000);
  ASSERT_TRUE(walk.ok());
  v1::OpenSession open = OpenFor(*walk, "phone-learns");
  open.set_fresh_device(false);
  {
    auto stream = client::SessionStream::Open(channel, open);
    ASSERT_TRUE(stream.ok());
    EXPECT_FALSE((*stream)->opened().has_step_length_m());
    for (const auto& batch : walk->batches) ASSERT_TRUE((*stream)->Send(batch).ok());
    ASSERT_TRUE((*stream)->Close().ok());
  }
  // The device row is written when the stream detaches; give it a moment.
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  auto again = client::SessionStream::Open(channel, open);
  ASSERT_TRUE(again.ok());
  EXPECT_TRUE((*again)->opened().has_step_length_m());
  EXPECT_NEAR((*again)->opened().step_length_m(), 0.72, 0.15);
  EXPECT_NE((*again)->opened().mag_calibration(), "none");
  (*again)->Abandon();
}

TEST(ServiceIdle, IdleSessionsAreClosedAndCanBeResumed) {
  const std::string dir = TempDir("idle");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--idle-timeout-s", "1"}))
      << server.error();
  auto channel = client::Connect(server.address());
  auto stub = v1::Navigation::NewStub(channel);
  grpc::ClientContext context;
  auto raw = stub->Navigate(&context);
  v1::NavigateRequest first;
  first.mutable_open()->set_device_id("phone-idle");
  ASSERT_TRUE(raw->Write(first));
  v1::NavigateResponse opened;
  ASSERT_TRUE(raw->Read(&opened));
  const std::string session = opened.opened().session_id();
  const std::string secret = opened.opened().resume_secret();
  v1::NavigateResponse more;
  EXPECT_FALSE(raw->Read(&more));  // the server ends the silent stream
  const grpc::Status s = raw->Finish();
  EXPECT_EQ(s.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED) << s.error_message();
  auto resumed = client::SessionStream::Resume(channel, session, secret);
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ((*resumed)->opened().last_sequence(), 0u);
  (*resumed)->Abandon();
}

TEST(ServiceLimits, SessionsPastTheLimitAreRefused) {
  const std::string dir = TempDir("limits");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--max-sessions", "1"}))
      << server.error();
  auto channel = client::Connect(server.address());
  v1::OpenSession open;
  open.set_device_id("one");
  auto first = client::SessionStream::Open(channel, open);
  ASSERT_TRUE(first.ok());
  open.set_device_id("two");
  auto second = client::SessionStream::Open(channel, open);
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.status().message().find("RESOURCE_EXHAUSTED"), std::string::npos)
      << second.status().message();
  EXPECT_EQ(server.Terminate(), 0);  // SIGTERM drains cleanly with a session open
}

// Over the batches-per-second quota the server refuses in the batch's
// problem with a wait, and the client waits, resumes and sends again: the
// whole walk arrives once, as if unlimited.
TEST(ServiceLimits, AClientOverTheBatchRateQuotaWaitsAndLosesNothing) {
  const std::string dir = TempDir("rate");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--max-batches-per-s-per-tenant", "5"}))
      << server.error();
  client::SimulatedWalk walk = Walk();
  constexpr size_t kBatches = 160;  // 150 at once (30 s at 5/s), then 5 a second
  ASSERT_GE(walk.batches.size(), kBatches);
  walk.batches.resize(kBatches);
  const auto open = OpenFor(walk, "phone-rate");
  auto stream = client::SessionStream::Open(client::Connect(server.address()), open);
  ASSERT_TRUE(stream.ok()) << stream.status().ToString();
  std::vector<v1::TrackPoint> live;
  ASSERT_NO_FATAL_FAILURE(SendWalk(**stream, walk, &live));
  EXPECT_GE((*stream)->rate_limited(), 1);
  const auto local = LocalTrack(walk, open);
  ExpectSameTrack(live, local);
  ExpectSameTrack(StoredTrack(server.address(), (*stream)->session_id()), local);
}

// ------------------------------------------------------ a recorded log

// A log with Wi-Fi scans through the server: the scans count as mode
// evidence, and the database never holds a BSSID or an SSID (hashed on the
// client, SSID never read), in any spelling.
TEST(ServiceData, WifiScansReachTheNavigatorButNoIdentifierIsStored) {
  const std::string dir = TempDir("wifi");
  const std::string log = dir + "/wifi.txt";
  {
    std::ofstream out(log);
    // 12 s at 50 Hz: a phone lying still, a quiet field (Table I row 8 says
    // outdoor), and a scan every 2 s of four strong access points.
    for (int k = 0; k < 600; ++k) {
      const double t = k * 0.02;
      char line[160];
      std::snprintf(line, sizeof line, "ACCE;%.3f;%.3f;0.0;0.0;9.81;3\n", t, 1000 + t);
      out << line;
      std::snprintf(line, sizeof line, "MAGN;%.3f;%.3f;0.0;20.0;-44.0;3\n", t, 1000 + t);
      out << line;
      if (k % 100 == 50) {
        const char* aps[] = {"A8:0C:CA:03:9D:D7", "a8:0c:ca:83:9d:d7", "74:ee:2a:cd:eb:43",
                             "0e:74:9c:a7:b2:e4"};
        for (int i = 0; i < 4; ++i) {
          std::snprintf(line, sizeof line, "WIFI;%.3f;%.3f;MySecretHomeNetwork;%s;2412;%d\n", t,
                        1000 + t, aps[i], -50 - i);
          out << line;
        }
      }
    }
  }
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr"})) << server.error();
  client::ReplayOptions options;
  options.input = log;
  client::RemoteReplayOptions remote;
  remote.server = server.address();
  ASSERT_EQ(client::ReplayToServer(options, remote, dir + "/server.csv"), 0);
  // The same walk without its scans: the quiet field alone calls it outdoor.
  options.wifi = false;
  int indoor_with = 0, indoor_without = 0;
  ASSERT_TRUE(client::ReplayOffline(options, [&](const core::NavUpdate& u) {
                indoor_without += u.mode == core::detect::Mode::kIndoor;
              }).ok());
  options.wifi = true;
  ASSERT_TRUE(client::ReplayOffline(options, [&](const core::NavUpdate& u) {
                indoor_with += u.mode == core::detect::Mode::kIndoor;
              }).ok());
  EXPECT_EQ(indoor_without, 0);
  EXPECT_GT(indoor_with, 5);
  std::ifstream served(dir + "/server.csv");
  std::stringstream rows;
  rows << served.rdbuf();
  EXPECT_NE(rows.str().find(",indoor,"), std::string::npos);
  EXPECT_EQ(server.Terminate(), 0);
  // Every byte the server wrote (database, WAL, shared memory).
  std::string bytes;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().filename().string().rfind("s.db", 0) != 0) continue;
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream b;
    b << in.rdbuf();
    bytes += b.str();
  }
  ASSERT_GT(bytes.size(), 1000u);
  for (const char* secret : {"MySecretHomeNetwork", "A8:0C:CA:03:9D:D7", "a8:0c:ca:03:9d:d7",
                             "a80cca039dd7", "A80CCA039DD7", "74:ee:2a:cd:eb:43", "74ee2acdeb43"}) {
    EXPECT_EQ(bytes.find(secret), std::string::npos) << secret << " is in the database";
  }
  // Nor as the 6 raw bytes of a MAC address.
  const std::string raw_mac("\xa8\x0c\xca\x03\x9d\xd7", 6);
  EXPECT_EQ(bytes.find(raw_mac), std::string::npos);
}

TEST(ServiceData, IpinLogThroughTheServerEqualsOffline) {
  SEAMNAV_REQUIRE_DATA("ipin2023");
  std::filesystem::path log;
  for (const auto& e : std::filesystem::recursive_directory_iterator(data_dir)) {
    if (e.path().filename().string().find("Trial51") != std::string::npos &&
        e.path().extension() == ".txt") {
      log = e.path();
      break;
    }
  }
  if (log.empty()) GTEST_SKIP() << "no Trial51 log under " << data_dir;
  const std::string dir = TempDir("ipin");
  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr"})) << server.error();
  client::ReplayOptions options;
  options.input = log;
  options.start_from_first_posi = true;
  ASSERT_TRUE(client::ReplayOfflineToCsv(options, dir + "/offline.csv").ok());
  client::RemoteReplayOptions remote;
  remote.server = server.address();
  ASSERT_EQ(client::ReplayToServer(options, remote, dir + "/server.csv"), 0);
  auto read = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  const std::string offline = read(dir + "/offline.csv"), served = read(dir + "/server.csv");
  EXPECT_GT(offline.size(), 10'000u);
  EXPECT_EQ(offline, served);  // same rows; positions identical, within 1 mm a fortiori
}

// Map matching in the service: an ILC 2020 floor plan imported with
// Maps.ImportMap (MAP_FORMAT_FLOOR_PLAN_GEOJSON) is stored, survives a
// restart, and matches a walk streamed to the server exactly as the offline
// replay matches it with the same plan; without the plan the server's track
// is a different (dead-reckoned) one.
TEST(ServiceData, IlcWalkMatchedToAnImportedFloorPlanEqualsOffline) {
  SEAMNAV_REQUIRE_DATA("ilc2020/site1/F1");
  const std::filesystem::path floor = data_dir;
  std::filesystem::path walk;
  for (const auto& e : std::filesystem::directory_iterator(floor / "path_data_files")) {
    if (e.path().extension() == ".txt" && (walk.empty() || e.path() < walk)) walk = e.path();
  }
  if (walk.empty()) GTEST_SKIP() << "no walk under " << floor;
  const std::string dir = TempDir("ilc-plan");
  auto read = [](const std::filesystem::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  };
  client::ReplayOptions options;
  options.format = client::LogFormat::kIlc;
  options.input = walk;
  options.start_from_first_posi = true;
  auto georef = logs::ReadIlcGeoref(floor / "geojson_map.json", floor / "floor_info.json");
  ASSERT_TRUE(georef.ok()) << georef.status().ToString();
  options.ilc_georef = *georef;

  ServerProcess server;
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--no-demo-map"})) << server.error();
  client::RemoteReplayOptions remote;
  remote.server = server.address();
  ASSERT_EQ(client::ReplayToServer(options, remote, dir + "/before.csv"), 0);

  client::MapImport import;
  import.file = (floor / "geojson_map.json").string();
  import.floor_plan = true;
  import.building_id = "site1_F1";
  ASSERT_EQ(client::MapsImport(server.address(), import), 0);
  ASSERT_EQ(server.Terminate(), 0);
  ASSERT_TRUE(server.Start(dir + "/s.db", 0, {"--no-ocr", "--no-demo-map"})) << server.error();
  remote.server = server.address();
  ASSERT_EQ(client::ReplayToServer(options, remote, dir + "/server.csv"), 0);

  formats::FloorPlanImport plan_import;
  plan_import.building_id = "site1_F1";
  auto plan = formats::ParseFloorPlanGeoJson(read(floor / "geojson_map.json"), plan_import);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  auto indoor = core::map::IndoorMap::Create(std::move(plan->map));
  ASSERT_TRUE(indoor.ok()) << indoor.status().ToString();
  options.map = std::make_shared<const core::map::IndoorMap>(std::move(*indoor));
  ASSERT_TRUE(client::ReplayOfflineToCsv(options, dir + "/offline.csv").ok());

  const std::string offline = read(dir + "/offline.csv"), served = read(dir + "/server.csv");
  EXPECT_GT(offline.size(), 2'000u);
  EXPECT_EQ(offline, served);
  EXPECT_NE(read(dir + "/before.csv"), served);
}

}  // namespace
}  // namespace seamnav
