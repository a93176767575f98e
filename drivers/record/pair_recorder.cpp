#include "drivers/record/pair_recorder.hpp"

#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <ctime>

namespace swba::drivers {

const char* RecordEndName(RecordEnd end) noexcept {
  switch (end) {
    case RecordEnd::kNotStarted: return "not started";
    case RecordEnd::kRecording: return "recording";
    case RecordEnd::kStopped: return "stopped";
    case RecordEnd::kDiskFull: return "disk full";
    case RecordEnd::kWriteError: return "write error";
  }
  return "?";
}

PairRecorder::~PairRecorder() { (void)Stop(); }

Status PairRecorder::Start(const PairRecorderConfig& config, RecordStorage* storage) noexcept {
  if (end() != RecordEnd::kNotStarted) return Status(StatusCode::kFailedPrecondition, "recorder already started");
  config_ = config;
  storage_ = storage != nullptr ? storage : &posix_;
  SWBA_RETURN_IF_ERROR(queue_.Allocate(config.queue_slots, config.width, config.height));
  SWBA_RETURN_IF_ERROR(encoder_.Init(config.width, config.height, config.png));
  const Status s = writer_.Open(storage_, config.directory, config.cameras, config.with_ground_truth);
  if (!s.ok()) {
    std::snprintf(failure_path_, sizeof(failure_path_), "%s", writer_.failed_path());
    return s;
  }
  end_.store(RecordEnd::kRecording, std::memory_order_release);
  stop_.store(false);
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  sched_param param{};
  param.sched_priority = 0;
  pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
  pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
  pthread_attr_setschedparam(&attr, &param);
  const int r = pthread_create(&thread_, &attr, &PairRecorder::ThreadMain, this);
  pthread_attr_destroy(&attr);
  if (r != 0) {
    end_.store(RecordEnd::kNotStarted, std::memory_order_release);
    writer_.Close();
    return Status(StatusCode::kIoError, "cannot create the recorder's writer thread", "pthread_create", r);
  }
  thread_started_ = true;
  // Start returns once the thread runs: the C library and a sanitizer runtime allocate for a
  // new thread as it starts (its stack attributes, its TLS), and that belongs to start-up,
  // not to the recording. Bounded: after 5 s the recording goes on without waiting.
  const timespec ms{0, 1000000};
  for (int i = 0; i < 5000 && !thread_running_.load(std::memory_order_acquire); ++i) nanosleep(&ms, nullptr);
  return Status::Ok();
}

bool PairRecorder::Offer(const hal::StereoFrame& frame, const RecordPose* pose) noexcept {
  const RecordEnd e = end();
  if (e != RecordEnd::kRecording) {
    if (e != RecordEnd::kNotStarted) not_recorded_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  return queue_.Offer(frame, pose);
}

void* PairRecorder::ThreadMain(void* self) noexcept {
  static_cast<PairRecorder*>(self)->Run();
  return nullptr;
}

void PairRecorder::Run() noexcept {
  // Nice 10 on this thread only: where the loop itself is SCHED_OTHER (no real-time rights)
  // the disk writes still yield to it. Refusal changes nothing else.
  (void)setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), 10);
  thread_running_.store(true, std::memory_order_release);
  for (;;) {
    RecordedPair* p = queue_.Take(100000000);  // 100 ms: the stop flag is looked at in between
    if (p == nullptr) {
      if (stop_.load(std::memory_order_acquire)) break;  // stop asked and the queue is empty
      continue;
    }
    if (end() != RecordEnd::kRecording) {
      not_recorded_.fetch_add(1, std::memory_order_relaxed);
      queue_.Done(p);
      continue;
    }
    const Status s = writer_.WritePair(*p, &encoder_);
    queue_.Done(p);
    const EurocWriterStats& ws = writer_.stats();
    written_.store(ws.written, std::memory_order_relaxed);
    out_of_order_.store(ws.out_of_order, std::memory_order_relaxed);
    png_bytes_.store(ws.png_bytes, std::memory_order_relaxed);
    if (!s.ok()) {
      failure_ = s;
      failure_errno_ = storage_->error_number();
      std::snprintf(failure_path_, sizeof(failure_path_), "%s", writer_.failed_path());
      // The pair that failed is not in the folder: it counts as not recorded.
      not_recorded_.fetch_add(1, std::memory_order_relaxed);
      const RecordEnd why = s.code() == StatusCode::kCapacityExceeded && failure_errno_ != 0 ? RecordEnd::kDiskFull
                                                                                             : RecordEnd::kWriteError;
      end_.store(why, std::memory_order_release);
      // stderr is unbuffered: this line does not allocate.
      std::fprintf(stderr, "recorder: %s writing %s (%s): recording ended after %llu pairs; the loop goes on\n",
                   RecordEndName(why), failure_path_, failure_errno_ != 0 ? std::strerror(failure_errno_) : s.message(),
                   static_cast<unsigned long long>(ws.written));
    }
  }
}

Status PairRecorder::Stop() noexcept {
  if (!thread_started_) return failure_;
  stop_.store(true, std::memory_order_release);
  queue_.Wake();
  pthread_join(thread_, nullptr);
  thread_started_ = false;
  writer_.Close();
  if (end() == RecordEnd::kRecording) end_.store(RecordEnd::kStopped, std::memory_order_release);
  return failure_;
}

PairRecorderStats PairRecorder::stats() const noexcept {
  const RecordQueueCounters q = queue_.counters();
  PairRecorderStats s;
  s.offered = q.offered + not_recorded_.load(std::memory_order_relaxed);
  s.dropped_oldest = q.dropped_oldest;
  s.refused = q.refused;
  s.written = written_.load(std::memory_order_relaxed);
  s.out_of_order = out_of_order_.load(std::memory_order_relaxed);
  s.not_recorded = not_recorded_.load(std::memory_order_relaxed);
  s.png_bytes = png_bytes_.load(std::memory_order_relaxed);
  return s;
}

void PairRecorder::FormatEnd(char* out, std::size_t n) const noexcept {
  const PairRecorderStats s = stats();
  const RecordEnd e = end();
  char why[EurocWriter::kMaxPath + 160] = "";
  if (e == RecordEnd::kDiskFull || e == RecordEnd::kWriteError) {
    std::snprintf(why, sizeof(why), " writing %s (%s)", failure_path_,
                  failure_errno_ != 0 ? std::strerror(failure_errno_) : failure_.message());
  }
  std::snprintf(out, n,
                "recorder: %s: %s%s; %llu pairs written (%.1f MB of PNG), %llu dropped (queue full, oldest first), "
                "%llu out of order, %llu not recorded after the end, %llu refused",
                directory(), RecordEndName(e), why, static_cast<unsigned long long>(s.written),
                static_cast<double>(s.png_bytes) * 1e-6, static_cast<unsigned long long>(s.dropped_oldest),
                static_cast<unsigned long long>(s.out_of_order), static_cast<unsigned long long>(s.not_recorded),
                static_cast<unsigned long long>(s.refused));
}

}  // namespace swba::drivers
