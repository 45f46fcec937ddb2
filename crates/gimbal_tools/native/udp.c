/* The floor of any DDS round trip here: a raw UDP ping-pong between two
 * processes on loopback, 64-byte datagrams, blocking sockets.
 *
 *   gimbal_native_udp echo PORT              (answers every datagram)
 *   gimbal_native_udp ping PORT RATE_HZ N    (N timed round trips after 200
 *                                             untimed ones; one JSON line:
 *                                             sent, received, p50_us, p99_us)
 */
#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include "timing.h"

int main(int argc, char **argv) {
  if (argc < 3 || (strcmp(argv[1], "echo") && strcmp(argv[1], "ping")) || (!strcmp(argv[1], "ping") && argc < 5)) {
    fprintf(stderr, "usage: gimbal_native_udp echo PORT | ping PORT RATE_HZ N\n");
    return 1;
  }
  int port = atoi(argv[2]);
  if (port <= 0 || port > 65535) {
    fprintf(stderr, "native_udp: PORT must be in 1..=65535, got %s\n", argv[2]);
    return 1;
  }
  int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) {
    perror("native_udp: socket");
    return 1;
  }
  struct sockaddr_in addr;
  memset(&addr, 0, sizeof addr);
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons((uint16_t)port);
  char buf[64];
  if (!strcmp(argv[1], "echo")) {
    if (bind(fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
      perror("native_udp: bind");
      return 1;
    }
    printf("ready\n");
    fflush(stdout);
    for (;;) {
      struct sockaddr_in from;
      socklen_t len = sizeof from;
      ssize_t k = recvfrom(fd, buf, sizeof buf, 0, (struct sockaddr *)&from, &len);
      if (k < 0) {
        if (errno == EINTR) continue;
        return 0;
      }
      (void)!sendto(fd, buf, (size_t)k, 0, (struct sockaddr *)&from, len);
    }
  }
  double rate = atof(argv[3]);
  long n = atol(argv[4]);
  if (!(rate > 0.0 && rate <= 100000.0) || n <= 0 || n > 10000000) {
    fprintf(stderr, "native_udp: RATE_HZ must be in (0, 100000], N in 1..=10000000 (got %s %s)\n", argv[3], argv[4]);
    return 1;
  }
  struct timeval tv = {0, 100000};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  long warm = 200, total = warm + n;
  double *rtt = malloc((size_t)n * sizeof(double));
  if (!rtt) return 1;
  size_t m = 0;
  int64_t period = (int64_t)(1e9 / rate), next = now_ns();
  for (long i = 0; i < total; i++) {
    next += period;
    struct timespec d;
    d.tv_sec = next / 1000000000LL;
    d.tv_nsec = next % 1000000000LL;
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &d, NULL);
    int64_t s = now_ns();
    memset(buf, 0, sizeof buf);
    memcpy(buf, &s, sizeof s);
    if (sendto(fd, buf, sizeof buf, 0, (struct sockaddr *)&addr, sizeof addr) < 0) continue;
    /* Wait for this datagram's echo (older ones, timed out, are skipped). */
    for (;;) {
      ssize_t k = recv(fd, buf, sizeof buf, 0);
      if (k < 0) break;
      int64_t got;
      memcpy(&got, buf, sizeof got);
      if (got == s) {
        if (i >= warm) rtt[m++] = (double)(now_ns() - s) / 1e3;
        break;
      }
    }
  }
  qsort(rtt, m, sizeof(double), cmp_double);
  printf("{\"sent\": %ld, \"received\": %zu, \"p50_us\": %.3f, \"p99_us\": %.3f, \"max_us\": %.3f}\n", n, m,
         quantile(rtt, m, 0.5), quantile(rtt, m, 0.99), m ? rtt[m - 1] : -1.0);
  return 0;
}
