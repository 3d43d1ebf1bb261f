// The ASL / EuRoC folder as a message source for the pipeline (hvio-run, and hvio run on an
// ASL folder): everything is read and checked before the run starts, so a bad file fails
// fast by name; what a real recording gets wrong (non-finite IMU rows, stamps that go back
// or jump, images listed but absent) is skipped and described, not fatal.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "hvio/core/messages.h"
#include "hvio/io/asl_image_reader.h"
#include "hvio/pipeline/pipeline.h"
#include "hvio/pipeline/stream_messages.h"

namespace hvio::io {

struct AslRecording {
  std::string mav0;  ///< the folder holding imu0/, cam0/, ...
  pipeline::RigCalibration rig;
  std::vector<ImuSample> imu;
  std::vector<PressureSample> pressure;      ///< empty without pressure0/
  AslImageList cams[2];                      ///< cam0, and cam1 where the rig is stereo
  TimeNs time_offset_ns = 0;                 ///< t_imu = t_cam + offset (applied in streamAsl)
  std::vector<std::string> nonfinite_notes;  ///< IMU rows skipped for a non-finite value, by file and line
  std::vector<std::string> stamp_notes;      ///< rows dropped for their stamp (io/stamp_filter.h)
  int missingImages() const { return cams[0].missing_images + cams[1].missing_images; }
};

/// `dir` with or without its mav0/ level. Throws InputError naming the file for what cannot
/// be read at all.
AslRecording readAslRecording(const std::string& dir, TimeNs max_clock_jump_ns);

/// Pushes the recording's messages in time order (IMU, then pressure, then cam0, then cam1 at
/// equal stamps) for the first max_duration_s of frames (0: all); the IMU and pressure a
/// little past the last frame, so that it is covered. Stops early when push returns false.
void streamAsl(const AslRecording& recording, double max_duration_s,
               const std::function<bool(pipeline::Message)>& push);

}  // namespace hvio::io
