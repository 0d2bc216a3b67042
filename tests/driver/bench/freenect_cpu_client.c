/*
 * CPU reference client for bench_cpu: Debian's libfreenect streams FREENECT_DEPTH_11BIT and
 * FREENECT_VIDEO_RGB (its own unpack and demosaic) until NFRAMES of each arrived, then prints
 *   cpu_s=<user+sys> wall_s=<from first frame> frames_depth=<n> frames_rgb=<n> threads=<name:ms,...>
 * measured with getrusage(RUSAGE_SELF) from the first frame to the last.
 */
#include <libfreenect.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <time.h>

#include "tests/driver/bench/thread_ticks.h"

static int depthFrames, videoFrames, want;
static double cpu0, wall0;

static double cpuNow(void)
{
	struct rusage ru;
	getrusage(RUSAGE_SELF, &ru);
	return (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec / 1e6 + (double)ru.ru_stime.tv_sec +
	       ru.ru_stime.tv_usec / 1e6;
}

static double wallNow(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + ts.tv_nsec / 1e9;
}

static void mark(void)
{
	if (depthFrames + videoFrames == 1) {
		cpu0 = cpuNow();
		wall0 = wallNow();
	}
}

static void onDepth(freenect_device *dev, void *data, uint32_t timestamp)
{
	(void)dev, (void)data, (void)timestamp;
	depthFrames++;
	mark();
}

static void onVideo(freenect_device *dev, void *data, uint32_t timestamp)
{
	(void)dev, (void)data, (void)timestamp;
	videoFrames++;
	mark();
}

int main(int argc, char **argv)
{
	want = argc > 1 ? atoi(argv[1]) : 150;
	freenect_context *ctx;
	freenect_device *dev;
	if (freenect_init(&ctx, NULL) < 0)
		return 1;
	freenect_set_log_level(ctx, FREENECT_LOG_ERROR);
	freenect_select_subdevices(ctx, (freenect_device_flags)(FREENECT_DEVICE_MOTOR | FREENECT_DEVICE_CAMERA));
	if (freenect_open_device(ctx, &dev, 0) < 0) {
		fprintf(stderr, "freenect-cpu-client: no device\n");
		return 1;
	}
	freenect_set_depth_mode(dev, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT));
	freenect_set_video_mode(dev, freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_VIDEO_RGB));
	freenect_set_depth_callback(dev, onDepth);
	freenect_set_video_callback(dev, onVideo);
	freenect_start_depth(dev);
	freenect_start_video(dev);
	const double deadline = wallNow() + 60;
	while ((depthFrames < want || videoFrames < want) && wallNow() < deadline) {
		struct timeval tv = {0, 100000};
		if (freenect_process_events_timeout(ctx, &tv) < 0)
			break;
	}
	const double cpu = cpuNow() - cpu0, wall = wallNow() - wall0;
	printf("cpu_s=%.4f wall_s=%.4f frames_depth=%d frames_rgb=%d", cpu, wall, depthFrames, videoFrames);
	printThreadTicks(stdout);
	printf("\n");
	freenect_stop_depth(dev);
	freenect_stop_video(dev);
	freenect_close_device(dev);
	freenect_shutdown(ctx);
	return depthFrames >= want && videoFrames >= want ? 0 : 1;
}
