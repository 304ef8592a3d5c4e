#include "training/optimizer.h"

#include <cmath>
#include <map>
#include <set>

#include "io/base/check.h"

namespace igev::training {

NamedParameters UniqueNamedParameters(const torch::nn::Module& module) {
  NamedParameters out;
  std::set<const void*> seen;
  for (const auto& item : module.named_parameters(/*recurse=*/true)) {
    const torch::Tensor& p = item.value();
    if (!p.defined() || !p.requires_grad()) continue;
    if (!seen.insert(p.unsafeGetTensorImpl()).second) continue;
    out.emplace_back(item.key(), p);
  }
  return out;
}

AdamW::AdamW(NamedParameters parameters, const AdamWOptions& options)
    : parameters_(std::move(parameters)), state_(parameters_.size()), options_(options) {
  THROW_CHECK_GE(options_.lr, 0.0) << "AdamW lr";
  THROW_CHECK_GE(options_.eps, 0.0) << "AdamW eps";
}

void AdamW::ZeroGrad() {
  for (auto& [name, p] : parameters_) {
    if (p.grad().defined()) {
      p.mutable_grad().reset();
    }
  }
}

void AdamW::Step() {
  torch::NoGradGuard no_grad;
  const double b1 = options_.beta1, b2 = options_.beta2;
  for (size_t i = 0; i < parameters_.size(); ++i) {
    torch::Tensor& p = parameters_[i].second;
    const torch::Tensor& g = p.grad();
    if (!g.defined()) continue;
    State& s = state_[i];
    if (!s.exp_avg.defined()) {
      s.exp_avg = torch::zeros_like(p, torch::MemoryFormat::Preserve);
      s.exp_avg_sq = torch::zeros_like(p, torch::MemoryFormat::Preserve);
    }
    ++s.step;
    p.mul_(1.0 - options_.lr * options_.weight_decay);
    s.exp_avg.mul_(b1).add_(g, 1.0 - b1);
    s.exp_avg_sq.mul_(b2).addcmul_(g, g, 1.0 - b2);
    const double bias1 = 1.0 - std::pow(b1, static_cast<double>(s.step));
    const double bias2 = 1.0 - std::pow(b2, static_cast<double>(s.step));
    const double step_size = options_.lr / bias1;
    const torch::Tensor denom = (s.exp_avg_sq.sqrt() / std::sqrt(bias2)).add_(options_.eps);
    p.addcdiv_(s.exp_avg, denom, -step_size);
  }
}

std::vector<std::pair<std::string, torch::Tensor>> AdamW::StateTensors() const {
  std::vector<std::pair<std::string, torch::Tensor>> out;
  for (size_t i = 0; i < parameters_.size(); ++i) {
    const State& s = state_[i];
    if (!s.exp_avg.defined()) continue;
    const std::string& name = parameters_[i].first;
    out.emplace_back(name + ".exp_avg", s.exp_avg.detach().to(torch::kCPU).contiguous());
    out.emplace_back(name + ".exp_avg_sq", s.exp_avg_sq.detach().to(torch::kCPU).contiguous());
    out.emplace_back(name + ".step", torch::tensor(static_cast<float>(s.step)));
  }
  return out;
}

void AdamW::LoadStateTensors(const std::vector<std::pair<std::string, torch::Tensor>>& state,
                             const std::string& source) {
  std::map<std::string, size_t> index;
  for (size_t i = 0; i < parameters_.size(); ++i) index[parameters_[i].first] = i;
  std::vector<State> loaded(parameters_.size());
  for (const auto& [key, t] : state) {
    const size_t dot = key.rfind('.');
    THROW_CHECK(dot != std::string::npos) << source << ": bad optimizer state name '" << key << "'";
    const std::string name = key.substr(0, dot), field = key.substr(dot + 1);
    const auto it = index.find(name);
    THROW_CHECK(it != index.end()) << source << ": optimizer state for unknown parameter '" << name << "'";
    const torch::Tensor& p = parameters_[it->second].second;
    State& s = loaded[it->second];
    if (field == "step") {
      s.step = static_cast<int64_t>(std::llround(t.item<double>()));
    } else {
      THROW_CHECK(field == "exp_avg" || field == "exp_avg_sq") << source << ": unknown optimizer field '" << key << "'";
      THROW_CHECK(t.sizes() == p.sizes()) << source << ": " << key << " has shape " << t.sizes() << ", the parameter "
                                          << p.sizes();
      torch::Tensor copy = torch::empty_like(p, torch::MemoryFormat::Preserve);
      copy.copy_(t.to(p.device(), p.scalar_type()));
      (field == "exp_avg" ? s.exp_avg : s.exp_avg_sq) = copy;
    }
  }
  for (size_t i = 0; i < loaded.size(); ++i) {
    const bool any = loaded[i].exp_avg.defined() || loaded[i].exp_avg_sq.defined() || loaded[i].step > 0;
    const bool all = loaded[i].exp_avg.defined() && loaded[i].exp_avg_sq.defined() && loaded[i].step > 0;
    THROW_CHECK(any == all) << source << ": incomplete optimizer state for '" << parameters_[i].first << "'";
  }
  state_ = std::move(loaded);
}

double ClipGradNorm(const NamedParameters& parameters, double max_norm) {
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> norms;
  std::vector<torch::Tensor> grads;
  for (const auto& [name, p] : parameters) {
    if (!p.grad().defined()) continue;
    grads.push_back(p.grad());
    norms.push_back(p.grad().norm(2));
  }
  if (grads.empty()) return 0.0;
  const torch::Tensor total = norms.size() == 1 ? norms[0] : torch::stack(norms).norm(2);
  const torch::Tensor coef = torch::clamp(max_norm / (total + 1e-6), c10::nullopt, 1.0);
  for (torch::Tensor& g : grads) g.mul_(coef.to(g.device()));
  return total.item<double>();
}

}  // namespace igev::training
