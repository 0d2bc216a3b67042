/*
 * A plain libfreenect client (Debian's libfreenect 0.5.3) for the interop tests:
 *   facekiosk-interop-freenect-client OUTDIR NFRAMES bayer|rgb
 * streams FREENECT_DEPTH_11BIT and FREENECT_VIDEO_BAYER (or RGB) from device 0 until NFRAMES frames
 * with distinct timestamps of each arrived, dumping every frame as OUTDIR/d-<timestamp>.bin and OUTDIR/v-<timestamp>.bin, reads the tilt
 * state and sets the LED once. Exit 0 when NFRAMES of each arrived, 1 otherwise (after 60 s at most).
 */
#include <libfreenect.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static const char *outDir;
static int depthFrames, videoFrames; /* distinct timestamps */
static uint32_t seen[2][4096];

/* \return 1 when `ts` is new for the stream */
static int firstTime(int stream, int count, uint32_t ts)
{
	for (int i = 0; i < count; i++) {
		if (seen[stream][i] == ts)
			return 0;
	}
	if (count < 4096)
		seen[stream][count] = ts;
	return 1;
}
static int depthBytes, videoBytes;

static void dump(char type, const void *data, int size, uint32_t timestamp)
{
	char path[4096];
	snprintf(path, sizeof(path), "%s/%c-%u.bin", outDir, type, timestamp);
	FILE *fp = fopen(path, "wb");
	if (!fp || fwrite(data, (size_t)size, 1, fp) != 1) {
		fprintf(stderr, "freenect-client: cannot write %s\n", path);
		exit(1);
	}
	fclose(fp);
}

static void onDepth(freenect_device *dev, void *data, uint32_t timestamp)
{
	(void)dev;
	dump('d', data, depthBytes, timestamp);
	depthFrames += firstTime(0, depthFrames, timestamp);
}

static void onVideo(freenect_device *dev, void *data, uint32_t timestamp)
{
	(void)dev;
	dump('v', data, videoBytes, timestamp);
	videoFrames += firstTime(1, videoFrames, timestamp);
}

int main(int argc, char **argv)
{
	if (argc != 4) {
		fprintf(stderr, "usage: %s OUTDIR NFRAMES bayer|rgb\n", argv[0]);
		return 2;
	}
	outDir = argv[1];
	int want = atoi(argv[2]);
	freenect_video_format vfmt = strcmp(argv[3], "rgb") == 0 ? FREENECT_VIDEO_RGB : FREENECT_VIDEO_BAYER;
	freenect_context *ctx;
	freenect_device *dev;
	if (freenect_init(&ctx, NULL) < 0) {
		fprintf(stderr, "freenect-client: freenect_init failed\n");
		return 1;
	}
	freenect_set_log_level(ctx, getenv("FREENECT_CLIENT_DEBUG") ? FREENECT_LOG_SPEW : FREENECT_LOG_WARNING);
	freenect_select_subdevices(ctx, (freenect_device_flags)(FREENECT_DEVICE_MOTOR | FREENECT_DEVICE_CAMERA));
	if (freenect_num_devices(ctx) < 1 || freenect_open_device(ctx, &dev, 0) < 0) {
		fprintf(stderr, "freenect-client: no device\n");
		return 1;
	}
	freenect_frame_mode dm = freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM, FREENECT_DEPTH_11BIT);
	freenect_frame_mode vm = freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM, vfmt);
	depthBytes = dm.bytes;
	videoBytes = vm.bytes;
	if (freenect_set_depth_mode(dev, dm) < 0 || freenect_set_video_mode(dev, vm) < 0) {
		fprintf(stderr, "freenect-client: cannot set modes\n");
		return 1;
	}
	freenect_set_depth_callback(dev, onDepth);
	freenect_set_video_callback(dev, onVideo);
	freenect_set_led(dev, LED_RED);
	if (freenect_update_tilt_state(dev) == 0) {
		freenect_raw_tilt_state *s = freenect_get_tilt_state(dev);
		printf("accel %d %d %d tilt %d\n", s->accelerometer_x, s->accelerometer_y, s->accelerometer_z,
		       s->tilt_angle);
	}
	if (freenect_start_depth(dev) < 0 || freenect_start_video(dev) < 0) {
		fprintf(stderr, "freenect-client: cannot start streams\n");
		return 1;
	}
	time_t deadline = time(NULL) + 60;
	while ((depthFrames < want || videoFrames < want) && time(NULL) < deadline) {
		if (freenect_process_events(ctx) < 0)
			break;
	}
	freenect_stop_depth(dev);
	freenect_stop_video(dev);
	freenect_close_device(dev);
	freenect_shutdown(ctx);
	printf("depth %d video %d\n", depthFrames, videoFrames);
	return depthFrames >= want && videoFrames >= want ? 0 : 1;
}
