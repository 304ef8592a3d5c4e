// The IGEV-MVS training task for the generic loop (training/trainer.h): DTU-layout batches
// (dtu_dataset.h), the authors' MVS loss, validation by abs_rel and the share within 1% of the
// depth. torch-free header.
#pragma once

#include <memory>

#include "training/trainer.h"

namespace igev::training {

// A TaskFactory: RunTraining(options, MakeMvsTask).
std::unique_ptr<TrainTask> MakeMvsTask(const TrainOptions& options);

}  // namespace igev::training
