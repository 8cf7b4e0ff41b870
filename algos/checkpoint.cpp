#include "algos/checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/error.h"

namespace itorl::algos {

void load_checked(torch::serialize::InputArchive& archive, torch::nn::Module& module,
                  const std::string& where) {
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& p : module.named_parameters(true))
    shapes.emplace_back(p.key(), p.value().sizes().vec());
  for (const auto& b : module.named_buffers(true))
    shapes.emplace_back(b.key(), b.value().sizes().vec());
  module.load(archive);
  auto now = module.named_parameters(true);
  auto buffers = module.named_buffers(true);
  for (const auto& [key, shape] : shapes) {
    const torch::Tensor* t = now.find(key);
    if (!t) t = buffers.find(key);
    if (t && t->sizes().vec() != shape)
      throw core::Error("", where + "/" + key,
                        "has shape " + c10::str(t->sizes()) +
                            " in the checkpoint, this configuration builds " +
                            c10::str(c10::IntArrayRef(shape)) + " (another architecture or size)");
  }
}

torch::Tensor rng_tensor(const core::Rng& rng) {
  const auto st = rng.state();
  std::vector<int64_t> v(st.begin(), st.end());
  return torch::tensor(v, torch::kLong);
}

core::Rng rng_from(const torch::Tensor& t) {
  core::Rng r;
  core::Rng::State st{};
  if (t.numel() != static_cast<int64_t>(st.size()))
    throw core::Error("", "rng", "expected " + std::to_string(st.size()) + " state words");
  for (size_t i = 0; i < st.size(); ++i)
    st[i] = static_cast<uint64_t>(t[static_cast<int64_t>(i)].item<int64_t>());
  r.set_state(st);
  return r;
}

torch::Tensor generator_state() { return at::detail::getDefaultCPUGenerator().get_state(); }

void set_generator_state(const torch::Tensor& s) {
  at::Generator generator = at::detail::getDefaultCPUGenerator();  // a handle to the global one
  generator.set_state(s);
}

void save_archive(const std::string& path,
                  const std::function<void(torch::serialize::OutputArchive&)>& write) {
  const auto folder = std::filesystem::path(path).parent_path();
  if (!folder.empty()) std::filesystem::create_directories(folder);
  core::AtomicFile out(path);
  torch::serialize::OutputArchive archive;
  write(archive);
  archive.save_to(out.temp_path());
  out.commit();
}

void load_archive(const std::string& path,
                  const std::function<void(torch::serialize::InputArchive&)>& read) {
  if (!std::filesystem::exists(path)) throw core::Error(path, "", "no checkpoint to resume from");
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path);
    read(archive);
  } catch (const core::Error& e) {
    throw core::Error(path, e.field(), e.message());
  } catch (const c10::Error& e) {
    throw core::Error(
        path, "",
        std::string("cannot resume (truncated, or made by another configuration?): ") +
            e.what_without_backtrace());
  }
}

void load_actor(const std::string& checkpoint, models::Actor& actor) {
  try {
    torch::serialize::InputArchive archive, sub;
    archive.load_from(checkpoint);
    archive.read("actor", sub);
    load_checked(sub, actor, "actor");
  } catch (const core::Error& e) {
    throw core::Error(checkpoint, e.field(), e.message());
  } catch (const c10::Error& e) {
    throw core::Error(checkpoint, "actor",
                      std::string("cannot load (truncated, or another architecture?): ") +
                          e.what_without_backtrace());
  }
}

}  // namespace itorl::algos
