// PyTorch checkpoints <-> LibTorch modules: conversion of the checkpoint reader's tensor records to
// torch::Tensor, strict state_dict loading with a complete mismatch report, and saving in the
// authors' format ({'model': OrderedDict('module.<name>' -> tensor)}, readable by torch.load).
//
// Key names are Python's state_dict() names: "<submodule path>.<parameter or buffer>", submodules
// joined by '.', Sequential/ModuleList children by their index. Undefined tensors (LibTorch registers
// e.g. a Conv's missing bias or an untracked BatchNorm's statistics as undefined) are not part of
// the state dict, as None is not in Python's.
#pragma once

#include <torch/nn/module.h>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "io/checkpoint/torch_archive.h"

namespace igev::core {

using NamedTorchTensors = std::vector<std::pair<std::string, torch::Tensor>>;

// Copies a record into a fresh contiguous CPU tensor of the same dtype (fp16/bf16 included),
// honouring the record's sizes, strides and storage offset.
torch::Tensor ToTorch(const ckpt::TensorRecord& record);
// The reverse: a contiguous CPU copy of `tensor` as a record owning its storage.
ckpt::TensorRecord FromTorch(const torch::Tensor& tensor);

// Reads a checkpoint's state dict (see ckpt::ReadStateDict for where it is found) in file order,
// removing `strip_prefix` from the names that start with it (nn.DataParallel's "module."); pass ""
// to keep names. Throws igev::DataError naming the file if the stripped names collide.
NamedTorchTensors LoadCheckpoint(const std::string& path, const std::string& strip_prefix = "module.");

// Reads a plain dict of tensors (the fixtures' .pt files), without torch::pickle_load.
std::map<std::string, torch::Tensor> LoadTensorFile(const std::string& path);

// The module's state dict in Python's order: for each module, its own parameters, then its own
// buffers, then its children recursively. Aliased submodules appear under every name they have.
NamedTorchTensors ModuleStateDict(const torch::nn::Module& module);

// "name [d0,d1,...]" per line, the format of ../shared/docs/igev_*_state_dict.txt.
std::string FormatManifest(const NamedTorchTensors& tensors);

// Differences between a module's state dict and a set of tensors.
struct StateDictMismatch {
  std::vector<std::string> missing;            // in the module, not in the tensors
  std::vector<std::string> unexpected;         // in the tensors, not in the module (or duplicated)
  std::vector<std::string> shape_mismatches;   // "name: expected [..] got [..]"
  std::vector<std::string> dtype_mismatches;   // "name: expected float32 got int64" (float<->integer only)

  bool ok() const {
    return missing.empty() && unexpected.empty() && shape_mismatches.empty() && dtype_mismatches.empty();
  }
  // Every difference, one per line, grouped by kind; "" if ok().
  std::string Report() const;
};

// Compares against module.named_parameters() + named_buffers() (recursive, undefined tensors
// skipped). Floating-point dtypes may differ (they are converted on load); a floating tensor for an
// integer buffer or vice versa is a dtype mismatch.
StateDictMismatch CompareStateDict(const torch::nn::Module& module, const NamedTorchTensors& tensors);

// Copies `tensors` into the module's parameters and buffers (under NoGradGuard, converting to each
// target's dtype and device). Throws igev::Error, whose message starts with `source` and lists every
// missing, unexpected and mismatched key, unless CompareStateDict(...).ok(); nothing is copied then.
void LoadStateDictStrict(torch::nn::Module& module, const NamedTorchTensors& tensors, const std::string& source);

// Warm start from another network's weights (e.g. the shipped IGEV-MVS model into IGEV-Stereo, whose
// feature network, hourglass and GRU share most names and shapes): copies every tensor whose name
// starts with one of `prefixes` (all names if empty) and whose name, shape and dtype class match a
// parameter or buffer of the module. Returns the names copied; everything else keeps its value.
struct PartialLoad {
  std::vector<std::string> loaded;
  std::vector<std::string> skipped;   // in the file and selected by prefix, but absent from the module,
                                      // of another shape or dtype class, or a repeated name
  std::vector<std::string> untouched; // module entries not loaded under any of their names (left at
                                      // their initialisation; an aliased tensor loaded under one name
                                      // is loaded)
};
PartialLoad LoadStateDictMatching(torch::nn::Module& module, const NamedTorchTensors& tensors,
                                  const std::vector<std::string>& prefixes = {});

// After loading: the names of `tensors` whose module parameter or buffer is not exactly the file's
// tensor converted to the module's dtype (a float16 file must widen to float32 exactly). Names not
// in the module are ignored (LoadStateDictStrict reports them).
std::vector<std::string> NotLoadedExactly(const torch::nn::Module& module, const NamedTorchTensors& tensors);

// Saves the module's state dict in the authors' format: names prefixed with `prefix`, wrapped in
// {wrap_key: ...} unless wrap_key is "". Atomic. torch.load reads it.
void SaveCheckpoint(const std::string& path, const torch::nn::Module& module, const std::string& prefix = "module.",
                    const std::string& wrap_key = "model");

}  // namespace igev::core
