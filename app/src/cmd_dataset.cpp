// himalaya dataset: training data for the neural denoiser (docs/training.md). Renders random scenes
// (scene/random_scene.h) with the path tracer and writes, per scene, the noisy colour at each
// sample count with the albedo and normal accumulated over the same samples, the reference (two
// independent halves that must agree) with its clean albedo and normal, as half-float EXR named as
// OIDN's training toolkit expects (<base>_<tag>.<feature>.exr, oidn-compat.md §6.1), and a
// <base>.json that marks the scene done. Resumable: finished (or dropped) scenes are skipped.
#include <himalaya/renderer/frame_loop.h>
#include <himalaya/renderer/renderer.h>
#include "commands.h"

#include <himalaya/base/atomic_file.h>
#include <himalaya/base/image_metrics.h>
#include <himalaya/io/image_io.h>
#include <himalaya/scene/random_scene.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>

namespace himalaya::app {

namespace {

struct DatasetArgs {
    std::string output;
    uint32_t scenes = 0;
    uint32_t valid = 0;  // 0: max(1, scenes / 8)
    uint64_t seed = 0;
    uint32_t size = 512;
    std::string spp = "1,2,4,8,16,32,64,128,256";
    uint32_t ref_spp = 8192;
    std::string env_dir;
    float ref_min_psnr = 38.0f;
    uint32_t max_bounces = 8;
    std::string shard;  // "I/N": this process renders the scenes whose position in the list is I mod N
    bool quiet = false;
};

// The hard cases the validation split must hold (issue 12), recognised in a scene's description.
const std::vector<std::string>& hard_case_tags() {
    static const std::vector<std::string> tags = {"glass",    "mirror",   "glossy",      "small-lights",
                                                  "caustics", "textures", "environment", "dark-interior"};
    return tags;
}

std::set<std::string> tags_of(const std::vector<std::string>& description) {
    std::set<std::string> tags;
    bool interior = false;
    bool glass_or_mirror = false;
    bool small_light = false;
    for (const std::string& line : description) {
        const auto has = [&line](const char* s) { return line.find(s) != std::string::npos; };
        if (has("layout: interior")) interior = true;
        if (line.rfind("object", 0) == 0) {
            if (has("glass")) tags.insert("glass"), glass_or_mirror = true;
            if (has("smooth metal")) tags.insert("mirror"), glass_or_mirror = true;
            if (has("plastic") || has("rough metal")) tags.insert("glossy");
        }
        if (line.rfind("floor", 0) == 0 || line.rfind("walls", 0) == 0 || line.rfind("ground", 0) == 0) {
            if (has("plastic")) tags.insert("glossy");
        }
        if (has("texture") && !has("0 procedural/model textures")) tags.insert("textures");
        if (line.rfind("small emitter", 0) == 0) tags.insert("small-lights"), small_light = true;
        if (line.rfind("environment: HDRI", 0) == 0) tags.insert("environment");
        // "lighting: target direct irradiance X at (...) (EV -0.5, ...": dim interiors.
        static const std::regex ev_re(R"(\(EV ([-+][0-9.]+))");
        std::smatch m;
        if (line.rfind("lighting:", 0) == 0 && std::regex_search(line, m, ev_re) && std::stof(m[1].str()) <= -0.3f) {
            tags.insert("dim");
        }
    }
    if (small_light && glass_or_mirror) tags.insert("caustics");
    if (interior && tags.count("dim")) tags.insert("dark-interior");
    tags.erase("dim");
    return tags;
}

// splitmix64: scene seeds of one dataset seed, split and index.
uint64_t mix_seed(uint64_t seed, uint64_t split, uint64_t index) {
    uint64_t z = seed * 0x9e3779b97f4a7c15ull + split * 0xbf58476d1ce4e5b9ull + index + 1;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

Result<std::vector<uint32_t>> parse_spp_list(const std::string& text) {
    std::vector<uint32_t> list;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const unsigned long v = std::strtoul(item.c_str(), &end, 10);
        if (item.empty() || *end != '\0' || v == 0 || v > 1000000 || item[0] == '-') {
            return make_error(ErrorCode::kInvalidArgument,
                              "--spp: '" + item + "' is not a sample count in [1, 1000000]");
        }
        list.push_back(uint32_t(v));
    }
    if (list.empty()) return make_error(ErrorCode::kInvalidArgument, "--spp: empty list");
    if (!std::is_sorted(list.begin(), list.end()) || std::adjacent_find(list.begin(), list.end()) != list.end()) {
        return make_error(ErrorCode::kInvalidArgument, "--spp: sample counts must be strictly increasing");
    }
    return list;
}

std::string tag_of(uint32_t spp) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%04u", spp);
    return buf;
}

base::HostImage rgb_of(const base::HostImage& rgba) {
    base::HostImage rgb(rgba.width, rgba.height, 3);
    for (size_t i = 0; i < rgba.pixel_count(); ++i) {
        for (int c = 0; c < 3; ++c) rgb.pixels[i * 3 + c] = rgba.pixels[i * rgba.channels + c];
    }
    return rgb;
}

// A running, sample-weighted mean of independent estimates of one image.
struct WeightedImage {
    base::HostImage sum;
    double weight = 0.0;
    void add(const base::HostImage& img, double w) {
        if (sum.empty()) sum = base::HostImage(img.width, img.height, img.channels);
        for (size_t i = 0; i < img.pixels.size(); ++i) sum.pixels[i] += float(double(img.pixels[i]) * w);
        weight += w;
    }
    [[nodiscard]] base::HostImage mean() const {
        base::HostImage m = sum;
        for (float& v : m.pixels) v = float(double(v) / weight);
        return m;
    }
};

struct SceneJob {
    std::string split;
    uint32_t index = 0;
    uint64_t seed = 0;
    std::vector<std::string> description;
    std::set<std::string> tags;
    [[nodiscard]] std::string base() const {
        char buf[32];
        std::snprintf(buf, sizeof(buf), "scene_%06u", index);
        return buf;
    }
};

// Renders with one renderer: seeds, sample counts, read-backs.
class SceneRenderer {
public:
    SceneRenderer(rhi::Context& ctx, renderer::Renderer& r, renderer::FrameLoop& loop, Progress& progress,
                  uint64_t& samples_done)
        : ctx_(ctx), r_(r), loop_(loop), progress_(progress), samples_done_(samples_done) {}

    // Restarts accumulation with `seed`.
    void restart(uint32_t seed) {
        renderer::RenderSettings s = r_.settings();
        s.path_tracing.seed = seed;
        r_.set_settings(s);
        r_.reset_accumulation();
        count_ = 0;
    }
    // Accumulates until `spp` samples were traced since restart().
    Status run_to(uint32_t spp) {
        for (; count_ < spp; ++count_) {
            auto value = loop_.run(r_);
            if (!value) return value.error();
            progress_.update(++samples_done_);
            if (ctx_.validation_message_count() > 0) {
                return make_error(ErrorCode::kInternal, "validation layer reported: " + ctx_.last_validation_message());
            }
        }
        if (r_.stats().sample_count != spp) {
            return make_error(ErrorCode::kInternal, "dataset: the renderer holds " +
                                                        std::to_string(r_.stats().sample_count) + " samples, not " +
                                                        std::to_string(spp));
        }
        return {};
    }
    Result<base::HostImage> read(renderer::Renderer::Aov aov) {
        auto img = r_.read_aov(aov);
        if (!img) return img.error();
        return rgb_of(*img);
    }

private:
    rhi::Context& ctx_;
    renderer::Renderer& r_;
    renderer::FrameLoop& loop_;
    Progress& progress_;
    uint64_t& samples_done_;
    uint32_t count_ = 0;
};

// Half-float EXR; values beyond the half range (a firefly's first samples) are clamped to it, NaN
// (never expected from the accumulation) becomes 0, so no file holds a non-finite value.
Status write_exr(const std::filesystem::path& path, const base::HostImage& img) {
    constexpr float kMaxHalf = 65504.0f;
    base::HostImage finite = img;
    for (float& v : finite.pixels) v = std::isnan(v) ? 0.0f : std::clamp(v, -kMaxHalf, kMaxHalf);
    return io::write_image(path, finite, io::WriteOptions{true});
}

Status write_json(const std::filesystem::path& path, const nlohmann::json& j) {
    return base::write_file_atomically(path, [&](const std::filesystem::path& temp) -> Status {
        std::ofstream f(temp);
        f << j.dump(2) << "\n";
        f.close();
        if (!f) return make_error(ErrorCode::kIoError, "cannot write '" + path.string() + "'");
        return {};
    });
}

// PSNR gain of the longer reference try: three times the samples of the first.
constexpr double kLongerTryGainDb = 4.77;

struct SceneResult {
    bool dropped = false;
    double halves_psnr = 0.0;
    uint32_t ref_spp = 0;
    double seconds = 0.0;
};

// Renders one scene's files into `dir`. Every image file is written before the JSON that marks the
// scene done; a dropped scene's image files are removed.
Result<SceneResult> render_scene(SceneRenderer& sr, const SceneJob& job, const DatasetArgs& args,
                                 const std::vector<uint32_t>& spp_list, const std::filesystem::path& dir) {
    using Aov = renderer::Renderer::Aov;
    const auto t0 = std::chrono::steady_clock::now();
    const std::string base = job.base();
    std::vector<std::filesystem::path> written;
    const auto put = [&](const std::string& tag, const char* feature, const base::HostImage& img) -> Status {
        const std::filesystem::path path = dir / (base + "_" + tag + "." + feature + ".exr");
        HIMALAYA_TRY(write_exr(path, img));
        written.push_back(path);
        return {};
    };
    // Three independent sample streams per scene: the noisy inputs and the reference's two halves.
    const auto stream_seed = [&](uint32_t stream) { return uint32_t(mix_seed(job.seed, 7, stream)); };

    sr.restart(stream_seed(0));
    for (const uint32_t spp : spp_list) {
        HIMALAYA_TRY(sr.run_to(spp));
        auto color = sr.read(Aov::kColor);
        if (!color) return color.error();
        auto albedo = sr.read(Aov::kAlbedo);
        if (!albedo) return albedo.error();
        auto normal = sr.read(Aov::kNormal);
        if (!normal) return normal.error();
        HIMALAYA_TRY(put(tag_of(spp), "hdr", *color));
        HIMALAYA_TRY(put(tag_of(spp), "alb", *albedo));
        HIMALAYA_TRY(put(tag_of(spp), "nrm", *normal));
    }

    // The reference: halves A and B, each a weighted mean of independent renders. When they disagree
    // (their PSNR after the display transform is low), each half is rendered once more with twice
    // the samples; if they still disagree the scene is dropped. A scene whose first halves are too far
    // off for the longer try to help (three times the samples: +4.77 dB if the noise falls as 1/N)
    // is dropped at once: such scenes took two thirds of the GPU time of the whole try.
    WeightedImage half[2], albedo, normal;
    SceneResult result;
    uint32_t half_spp = std::max(1u, args.ref_spp / 2);
    uint32_t stream = 1;
    for (int attempt = 0; attempt < 2; ++attempt) {
        for (auto& h : half) {
            sr.restart(stream_seed(stream++));
            HIMALAYA_TRY(sr.run_to(half_spp));
            auto color = sr.read(Aov::kColor);
            if (!color) return color.error();
            h.add(*color, half_spp);
            auto a = sr.read(Aov::kAlbedo);
            if (!a) return a.error();
            albedo.add(*a, half_spp);
            auto n = sr.read(Aov::kNormal);
            if (!n) return n.error();
            normal.add(*n, half_spp);
        }
        result.ref_spp += 2 * half_spp;
        // The reference's own error is about half the halves' difference: + 6.02 dB.
        result.halves_psnr =
            base::psnr(base::display_transform(half[0].mean()), base::display_transform(half[1].mean()));
        if (result.halves_psnr + 6.02 >= double(args.ref_min_psnr)) break;
        if (attempt == 1 || result.halves_psnr + 6.02 + kLongerTryGainDb < double(args.ref_min_psnr)) {
            result.dropped = true;
            break;
        }
        half_spp *= 2;
    }
    if (result.dropped) {
        for (const auto& p : written) std::filesystem::remove(p);
    } else {
        WeightedImage ref;
        ref.add(half[0].mean(), half[0].weight);
        ref.add(half[1].mean(), half[1].weight);
        HIMALAYA_TRY(put("ref", "hdr", ref.mean()));
        HIMALAYA_TRY(put("ref", "alb", albedo.mean()));
        HIMALAYA_TRY(put("ref", "nrm", normal.mean()));
    }
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    nlohmann::json j;
    j["scene"] = "random:" + std::to_string(job.seed);
    j["seed"] = job.seed;
    j["split"] = job.split;
    j["exposure"] = 1.0;
    j["size"] = args.size;
    j["spp"] = spp_list;
    j["ref_spp"] = result.ref_spp;
    j["ref_halves_psnr"] = std::isfinite(result.halves_psnr) ? result.halves_psnr : 999.0;
    j["dropped"] = result.dropped;
    j["tags"] = std::vector<std::string>(job.tags.begin(), job.tags.end());
    j["description"] = job.description;
    j["seconds"] = result.seconds;
    HIMALAYA_TRY(write_json(dir / (base + ".json"), j));
    return result;
}

Result<SceneJob> make_job(const std::string& split, uint32_t index, uint64_t seed,
                          const scene::RandomSceneOptions& options) {
    auto generated = scene::generate_random_scene(seed, options);
    if (!generated) return generated.error();
    SceneJob job{split, index, seed, generated->description, tags_of(generated->description)};
    return job;
}

// The validation scenes: candidates from their own seed stream, taken first where they add a hard
// case the split lacks, then in order; at most 64 candidates per scene are examined.
Result<std::vector<SceneJob>> choose_validation(const DatasetArgs& args, uint32_t count,
                                                const scene::RandomSceneOptions& options) {
    std::vector<SceneJob> chosen;
    std::vector<SceneJob> rest;
    std::set<std::string> covered;
    const size_t wanted_tags = hard_case_tags().size();
    for (uint32_t c = 0; c < count * 64 && chosen.size() < count; ++c) {
        auto job = make_job("valid", 0, mix_seed(args.seed, 2, c), options);
        if (!job) return job.error();
        const bool adds = std::any_of(job->tags.begin(), job->tags.end(),
                                      [&](const std::string& t) { return covered.count(t) == 0; });
        if (adds && covered.size() < wanted_tags) {
            covered.insert(job->tags.begin(), job->tags.end());
            chosen.push_back(std::move(*job));
        } else {
            rest.push_back(std::move(*job));
        }
        if (covered.size() >= wanted_tags) {
            while (chosen.size() < count && !rest.empty()) {
                chosen.push_back(std::move(rest.front()));
                rest.erase(rest.begin());
            }
        }
    }
    for (size_t i = 0; chosen.size() < count && i < rest.size(); ++i) chosen.push_back(rest[i]);
    std::sort(chosen.begin(), chosen.end(), [](const SceneJob& a, const SceneJob& b) { return a.seed < b.seed; });
    for (uint32_t i = 0; i < chosen.size(); ++i) chosen[i].index = i;
    return chosen;
}

Status run_dataset(const DatasetArgs& args, const CommonOptions& common) {
    if (args.output.empty()) return make_error(ErrorCode::kInvalidArgument, "--output DIR is required");
    if (args.scenes == 0) return make_error(ErrorCode::kInvalidArgument, "--scenes must be at least 1");
    if (args.size < 16 || args.size > 4096) {
        return make_error(ErrorCode::kInvalidArgument, "--size must be in [16, 4096] (OIDN's trainer needs >= 256)");
    }
    if (args.ref_spp < 2) return make_error(ErrorCode::kInvalidArgument, "--ref-spp must be at least 2");
    if (!std::isfinite(args.ref_min_psnr))
        return make_error(ErrorCode::kInvalidArgument, "--ref-min-psnr must be finite");
    auto spp_list = parse_spp_list(args.spp);
    if (!spp_list) return spp_list.error();
    uint32_t shard_index = 0, shard_count = 1;
    if (!args.shard.empty()) {
        char tail = 0;
        if (std::sscanf(args.shard.c_str(), "%u/%u%c", &shard_index, &shard_count, &tail) != 2 || shard_count == 0 ||
            shard_index >= shard_count) {
            return make_error(ErrorCode::kInvalidArgument, "--shard '" + args.shard + "': use I/N with 0 <= I < N");
        }
    }
    if (spp_list->back() >= args.ref_spp) {
        return make_error(ErrorCode::kInvalidArgument, "--ref-spp must exceed the largest --spp");
    }
    scene::RandomSceneOptions options;
    if (!args.env_dir.empty()) {
        if (!std::filesystem::is_directory(args.env_dir)) {
            return make_error(ErrorCode::kNotFound, "--env-dir '" + args.env_dir + "' is not a folder");
        }
        for (const auto& entry : std::filesystem::directory_iterator(args.env_dir)) {
            const std::string ext = extension_of(entry.path());
            if (entry.is_regular_file() && (ext == "exr" || ext == "hdr")) options.hdri_files.push_back(entry.path());
        }
        std::sort(options.hdri_files.begin(), options.hdri_files.end());
        if (options.hdri_files.empty()) {
            return make_error(ErrorCode::kNotFound, "--env-dir '" + args.env_dir + "' holds no .exr or .hdr file");
        }
    }
    const std::filesystem::path root(args.output);
    std::error_code ec;
    for (const char* split : {"train", "valid"}) {
        std::filesystem::create_directories(root / split, ec);
        if (ec)
            return make_error(ErrorCode::kIoError, "cannot create '" + (root / split).string() + "': " + ec.message());
    }

    // The scene list: the validation split first (a run cut short still has it), then the training
    // scenes by index.
    const uint32_t valid_count = args.valid ? args.valid : std::max(1u, args.scenes / 8);
    auto valid = choose_validation(args, valid_count, options);
    if (!valid) return valid.error();
    std::vector<SceneJob> jobs = *valid;
    std::set<uint64_t> valid_seeds;
    for (const SceneJob& v : *valid) valid_seeds.insert(v.seed);
    for (uint32_t i = 0; i < args.scenes; ++i) {
        const uint64_t seed = mix_seed(args.seed, 1, i);
        if (valid_seeds.count(seed))
            return make_error(ErrorCode::kInternal, "a training seed equals a validation seed");
        SceneJob job{"train", i, seed, {}, {}};
        jobs.push_back(std::move(job));
    }

    std::vector<const SceneJob*> todo;
    for (size_t i = 0; i < jobs.size(); ++i) {
        if (i % shard_count != shard_index) continue;
        const SceneJob& job = jobs[i];
        if (!std::filesystem::exists(root / job.split / (job.base() + ".json"))) todo.push_back(&job);
    }
    const size_t skipped = (jobs.size() + shard_count - 1 - shard_index) / shard_count - todo.size();
    if (!args.quiet) {
        std::fprintf(stderr, "himalaya: dataset %s: %u training + %zu validation scenes of %ux%u, %zu to render%s\n",
                     root.string().c_str(), args.scenes, valid->size(), args.size, args.size, todo.size(),
                     skipped ? (" (" + std::to_string(skipped) + " already done)").c_str() : "");
    }

    if (!todo.empty()) {
        auto ctx = make_context(common);
        if (!ctx) return ctx.error();
        rhi::Context& c = **ctx;
        renderer::RenderSettings settings;
        settings.mode = renderer::RenderMode::kPathTracing;
        settings.target_samples = 0;
        settings.denoise_enabled = false;
        settings.path_tracing.max_bounces = args.max_bounces;
        const uint64_t per_scene = spp_list->back() + args.ref_spp;
        Progress progress("dataset", per_scene * todo.size(), "spp");
        uint64_t samples_done = 0;
        std::unique_ptr<renderer::Renderer> r;
        auto loop = renderer::FrameLoop::create(c);
        if (!loop) return loop.error();
        for (size_t n = 0; n < todo.size(); ++n) {
            SceneJob job = *todo[n];
            auto generated = scene::generate_random_scene(job.seed, options);
            if (!generated) return generated.error();
            job.description = generated->description;
            job.tags = tags_of(job.description);
            if (!r) {
                auto created = renderer::Renderer::create(c, std::move(generated->scene), VK_FORMAT_R8G8B8A8_SRGB,
                                                          {args.size, args.size}, settings);
                if (!created) return created.error();
                r = std::move(*created);
            } else {
                HIMALAYA_TRY(r->set_scene(std::move(generated->scene)));
            }
            SceneRenderer sr(c, *r, **loop, progress, samples_done);
            auto result = render_scene(sr, job, args, *spp_list, root / job.split);
            if (!result) return result.error();
            samples_done = (n + 1) * per_scene;
            progress.update(samples_done);
            if (!args.quiet) {
                std::fprintf(stderr,
                             "himalaya: dataset %zu/%zu %s/%s (random:%llu): %.1f s, ref %u spp, halves %.1f dB%s\n",
                             n + 1, todo.size(), job.split.c_str(), job.base().c_str(),
                             static_cast<unsigned long long>(job.seed), result->seconds, result->ref_spp,
                             result->halves_psnr, result->dropped ? ", dropped (reference too noisy)" : "");
            }
        }
        progress.finish();
        HIMALAYA_TRY(c.wait_idle());
    }

    // The manifest, from the scenes' JSON files (so that it covers resumed and sharded runs), once
    // every scene is done.
    const size_t unfinished = size_t(std::count_if(jobs.begin(), jobs.end(), [&](const SceneJob& job) {
        return !std::filesystem::exists(root / job.split / (job.base() + ".json"));
    }));
    if (unfinished > 0) {
        if (!args.quiet) {
            std::fprintf(stderr, "himalaya: dataset %s: shard done; %zu scenes of other shards still to render\n",
                         root.string().c_str(), unfinished);
        }
        return {};
    }
    nlohmann::json manifest;
    manifest["seed"] = args.seed;
    manifest["size"] = args.size;
    manifest["spp"] = *spp_list;
    manifest["ref_spp"] = args.ref_spp;
    manifest["ref_min_psnr"] = args.ref_min_psnr;
    std::map<std::string, uint32_t> tag_counts;
    uint32_t dropped = 0;
    for (const SceneJob& job : jobs) {
        std::ifstream f(root / job.split / (job.base() + ".json"));
        nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
        if (j.is_discarded()) {
            return make_error(ErrorCode::kFormatError, "'" + (root / job.split / (job.base() + ".json")).string() +
                                                           "' is not valid JSON (delete it to re-render the scene)");
        }
        const bool was_dropped = j.value("dropped", false);
        dropped += was_dropped ? 1 : 0;
        manifest[job.split].push_back({{"base", job.base()}, {"seed", job.seed}, {"dropped", was_dropped}});
        if (job.split == "valid" && !was_dropped) {
            for (const auto& t : j.value("tags", std::vector<std::string>{})) ++tag_counts[t];
        }
    }
    manifest["dropped"] = dropped;
    manifest["valid_hard_cases"] = tag_counts;
    HIMALAYA_TRY(write_json(root / "dataset.json", manifest));
    if (!args.quiet) {
        std::string missing;
        for (const std::string& t : hard_case_tags()) {
            if (!tag_counts.count(t)) missing += (missing.empty() ? "" : ", ") + t;
        }
        std::fprintf(
            stderr, "himalaya: dataset %s: %zu scenes, %u dropped (reference halves disagree)%s\n",
            root.string().c_str(), jobs.size(), dropped,
            missing.empty() ? "; validation covers every hard case" : ("; validation lacks: " + missing).c_str());
    }
    return {};
}

}  // namespace

void add_dataset_command(CLI::App& app, CommonOptions& common, int* exit_code) {
    auto args = std::make_shared<DatasetArgs>();
    auto* cmd = app.add_subcommand(
        "dataset", "render random scenes into a denoiser training set (noisy colour + aux per spp, references)");
    cmd->add_option("--output,-o", args->output, "dataset folder (train/ and valid/ inside)")->required();
    cmd->add_option("--scenes", args->scenes, "training scenes")->required();
    cmd->add_option("--valid", args->valid, "validation scenes (default: scenes / 8, at least 1)");
    cmd->add_option("--seed", args->seed, "dataset seed (scene seeds derive from it)")->capture_default_str();
    cmd->add_option("--size", args->size, "image width and height")->capture_default_str();
    cmd->add_option("--spp", args->spp, "noisy sample counts, increasing")->capture_default_str();
    cmd->add_option("--ref-spp", args->ref_spp, "reference samples (two independent halves)")->capture_default_str();
    cmd->add_option(
           "--ref-min-psnr", args->ref_min_psnr,
           "least estimated reference PSNR (dB, from the halves); else render longer (if that can reach it) or drop")
        ->capture_default_str();
    cmd->add_option("--env-dir", args->env_dir,
                    "environment maps (.exr/.hdr) to choose from instead of the bundled HDRIs");
    cmd->add_option("--max-bounces", args->max_bounces, "path length")->capture_default_str();
    cmd->add_option("--shard", args->shard, "I/N: render every N-th scene from the I-th (parallel processes)");
    cmd->add_flag("--quiet,-q", args->quiet, "no per-scene lines");
    cmd->callback([args, &common, exit_code] {
        const Status st = run_dataset(*args, common);
        *exit_code = st ? 0 : report(st.error());
    });
}

}  // namespace himalaya::app
