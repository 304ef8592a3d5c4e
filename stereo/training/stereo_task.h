// The IGEV-Stereo training task for the generic loop (training/trainer.h): Scene Flow / KITTI /
// Middlebury batches (stereo_dataset.h) with the authors' augmentor and loss, freeze_bn, validation
// by EPE and bad-3. torch-free header.
#pragma once

#include <memory>

#include "training/trainer.h"

namespace igev::training {

// A TaskFactory: RunTraining(options, MakeStereoTask).
std::unique_ptr<TrainTask> MakeStereoTask(const TrainOptions& options);

}  // namespace igev::training
