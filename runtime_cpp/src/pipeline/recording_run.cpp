#include "hvio/pipeline/recording_run.h"

#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <opencv2/core/utility.hpp>

#include "hvio/core/errors.h"
#include "hvio/io/asl_source.h"

namespace hvio::pipeline {

namespace fs = std::filesystem;

namespace {

double nowMs() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

constexpr int kPollMs = 50;
constexpr size_t kInputCapacity = 256;  // messages queued before decoding (~25 frames with their IMU)  // how often a
                                        // waiting run looks at its stop flag (Ctrl-C within 0.1 s)

}  // namespace

StagedFolder::StagedFolder(const std::string& final_dir, bool overwrite) : final_(final_dir) {
  std::error_code ec;
  if (fs::exists(final_, ec) && !(fs::is_directory(final_, ec) && fs::is_empty(final_, ec)) && !overwrite) {
    throw InputError(final_ + ": the run folder exists and is not empty; choose another --out or pass --overwrite");
  }
  if (fs::exists(final_, ec) && !fs::is_directory(final_, ec))
    throw InputError(final_ + ": exists and is not a folder");
  const fs::path p = fs::absolute(fs::path(final_)).lexically_normal();
  const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
  fs::create_directories(parent, ec);
  if (ec) throw InputError(parent.string() + ": cannot create the folder (" + ec.message() + ")");
  staging_ = (parent / ("." + p.filename().string() + ".partial-" + std::to_string(::getpid()))).string();
  fs::remove_all(staging_, ec);
  fs::create_directory(staging_, ec);
  if (ec) throw InputError(staging_ + ": cannot create the run folder (" + ec.message() + ")");
}

StagedFolder::~StagedFolder() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

bool StagedFolder::written() const {
  std::error_code ec;
  return fs::is_directory(staging_, ec) && !fs::is_empty(staging_, ec);
}

void StagedFolder::commit() {
  std::error_code ec;
  const std::string old = staging_ + ".old";
  fs::remove_all(old, ec);
  if (fs::exists(final_, ec)) {
    fs::rename(final_, old, ec);
    if (ec) throw InputError(final_ + ": cannot replace the folder (" + ec.message() + ")");
  }
  fs::rename(staging_, final_, ec);
  if (ec) throw InputError(final_ + ": cannot move the run into place (" + ec.message() + ")");
  committed_ = true;
  fs::remove_all(old, ec);
}

RecordingRun::RecordingRun(const std::string& out_dir, const RuntimeOptions& options, const RigCalibration& rig,
                           RunContext context)
    : context_(std::move(context)) {
  cv::setNumThreads(1);  // the speed targets are stated single-threaded
  report_ = std::make_unique<RunReport>(out_dir);
  pipeline_ = std::make_unique<Pipeline>(options, rig, report_.get());
  runner_ = std::make_unique<StreamRunner>(*pipeline_, kInputCapacity, options.stream.decode_workers);
  wall0_ms_ = nowMs();
}

RecordingRun::~RecordingRun() {
  if (runner_) runner_->cancel();
}

bool RecordingRun::push(Message message) { return runner_->push(std::move(message)); }

void RecordingRun::cancel() {
  context_.interrupted = true;
  runner_->cancel();
}

nlohmann::json RecordingRun::finish(const std::atomic<bool>* stop) {
  if (finished_) throw std::logic_error("RecordingRun::finish called twice");
  finished_ = true;
  while (!runner_->waitDone(kPollMs)) {
    if (stop && stop->load()) cancel();
  }
  if (stop && stop->load()) context_.interrupted = true;
  try {
    runner_->finish();
  } catch (const std::exception& e) {
    report_->fail(e.what(), context_);
    throw;
  }
  context_.wall_s = (nowMs() - wall0_ms_) / 1e3;
  context_.pipeline_cpu_s = runner_->pipelineCpuMs() / 1e3;
  context_.decode_cpu_s = runner_->decodeCpuMs() / 1e3;
  return report_->close(pipeline_->summary(), context_);
}

nlohmann::json runAslSequence(const RunRequest& req, const RuntimeOptions& options) {
  const io::AslRecording rec = io::readAslRecording(req.sequence_dir, secondsToNs(options.stream.max_clock_jump_s));
  RunContext context;
  context.sequence = req.sequence_dir;
  context.source_format = "asl";
  context.config_path = req.config_path;
  context.config = nlohmann::json::parse(options.toJson());
  for (const auto& n : rec.nonfinite_notes) context.source_notes.push_back({SourceNoteKind::kNonFinite, n});
  for (const auto& n : rec.stamp_notes) context.source_notes.push_back({SourceNoteKind::kStamp, n});
  context.missing_images = rec.missingImages();
  RecordingRun run(req.out_dir, options, rec.rig, context);
  io::streamAsl(rec, req.max_duration_s, [&](Message m) {
    if (req.stop && req.stop->load()) return false;
    return run.push(std::move(m));
  });
  return run.finish(req.stop);
}

}  // namespace hvio::pipeline
