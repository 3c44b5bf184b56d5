#include "cli/common.h"

#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <mutex>

#include <fmt/core.h>

namespace sartor::cli {

bool g_quiet = false;

void print_json(const nlohmann::json& doc) { std::cout << doc.dump(2) << "\n"; }

void log(const std::string& line) {
  if (!g_quiet) std::cerr << "sartor: " << line << "\n";
}

namespace {
std::mutex g_progress_mutex;
double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}
}  // namespace

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), is_tty_(::isatty(2) && !g_quiet) {}

Progress::~Progress() {
  if (is_tty_) {
    std::lock_guard lock(g_progress_mutex);
    last_draw_ = -1;
    draw();
    std::fputc('\n', stderr);
  }
}

void Progress::tick(std::size_t n) {
  std::lock_guard lock(g_progress_mutex);
  done_ += n;
  if (is_tty_ && now_s() - last_draw_ > 0.1) draw();
}

void Progress::draw() {
  last_draw_ = now_s();
  const int width = 30;
  double frac = total_ ? std::min(1.0, double(done_) / double(total_)) : 1.0;
  int filled = int(frac * width + 0.5);
  std::string bar(filled, '#');
  bar.resize(width, '.');
  std::fprintf(stderr, "\r%s [%s] %zu/%zu", label_.c_str(), bar.c_str(), done_, total_);
  std::fflush(stderr);
}

}  // namespace sartor::cli
