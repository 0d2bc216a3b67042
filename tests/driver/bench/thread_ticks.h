#pragma once

/*
 * printThreadTicks(): " threads=name:ms,name:ms,..." for every thread of this process, its user+sys
 * CPU since it started (utime + stime of /proc/self/task/TID/stat, in clock ticks, printed as ms).
 * Plain C: shared by the two CPU clients (ours is C++, libfreenect's C). Call it while the threads
 * still run.
 */
#include <dirent.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

static inline void printThreadTicks(FILE *out)
{
	DIR *dir = opendir("/proc/self/task");
	if (!dir)
		return;
	const long msPerTick = 1000 / sysconf(_SC_CLK_TCK);
	fputs(" threads=", out);
	struct dirent *e;
	while ((e = readdir(dir))) {
		if (e->d_name[0] == '.')
			continue;
		char path[300], line[512], name[32] = "?";
		snprintf(path, sizeof(path), "/proc/self/task/%s/stat", e->d_name);
		FILE *f = fopen(path, "r");
		if (!f)
			continue;
		const size_t n = fread(line, 1, sizeof(line) - 1, f);
		fclose(f);
		line[n] = '\0';
		/* "tid (comm) state ...": comm may hold spaces, so split at the last ')' */
		char *open = strchr(line, '('), *close = strrchr(line, ')');
		if (!open || !close || close < open)
			continue;
		const size_t len = (size_t)(close - open - 1) < sizeof(name) - 1 ? (size_t)(close - open - 1) : sizeof(name) - 1;
		memcpy(name, open + 1, len);
		name[len] = '\0';
		for (char *c = name; *c; c++)
			if (*c == ' ' || *c == ',' || *c == ':')
				*c = '_';
		unsigned long utime = 0, stime = 0;
		/* after ')': state ppid pgrp session tty tpgid flags minflt cminflt majflt cmajflt utime stime */
		if (sscanf(close + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &utime, &stime) == 2)
			fprintf(out, "%s:%lu,", name, (utime + stime) * (unsigned long)msPerTick);
	}
	closedir(dir);
}
