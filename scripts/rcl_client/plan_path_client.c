// A compiled plan_path client over the rcl C API: the round trip as Nav2 (rclcpp) sees it.
//
//   plan_path_client [--service plan_path] [--frame map] [--wait 30] [--timeout 60]
//                    [--resend-after 10] [--depth 1000] [--node-name lego_rcl_client]
//                    [--queries FILE] [--out FILE]
//
// Creates a node and a client of the lego_planner node's PlanPath service, waits for the server,
// prints "ready <ns waited>", then reads queries one a line (from --queries FILE, or stdin so a
// driver can interleave them with other clients' requests):
//
//   sx sy gx gy [syaw gyaw]      start and goal in --frame, metres / radians (use_start true)
//
// (blank lines and lines starting with '#' are skipped) and sends each one alone, waiting for its
// reply before reading the next line. Per query one line, flushed at once, on stdout (and in
// --out FILE):
//
//   reply <index> <round_trip_ns> <error_code> <poses> <planning_time_ns> <client_cpu_ns>
//   timeout <index> <waited_ns>
//
// round_trip_ns is CLOCK_MONOTONIC from just before rcl_send_request to just after the
// rcl_take_response that returned this request's reply (rcl_wait on the client in between), so it
// includes the reply's deserialization into the C message, as an rclcpp client's would; building
// the request is outside it. client_cpu_ns is this process's CPU time (all threads: the DDS
// receive threads too, CLOCK_PROCESS_CPUTIME_ID) over the same span. A reply whose sequence number is not one of this query's requests (a
// late reply to an earlier, resent or timed-out request) is taken and dropped.
//
// Response QoS: reliable, volatile, keep last --depth (1000). With rmw_fastrtps every client of a
// service receives every reply, to any client, and keeps only its own; a shallow history loses
// its own reply while many others arrive (lego_planner_ros/qos.py, the README's ROS section).
//
// Exit codes: 0 all answered (EOF), 2 bad arguments or a malformed query line, 3 the server was
// not available within --wait, 4 an rcl call failed, 5 at least one query timed out.
// The rcl / rosidl libraries are found through LD_LIBRARY_PATH (the typesupport dispatch of
// rosidl_typesupport_c looks its libraries up there); scripts/rcl_client/compiled_client.py sets
// it, builds this file and drives it.

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <rcl/client.h>
#include <rcl/error_handling.h>
#include <rcl/graph.h>
#include <rcl/rcl.h>
#include <rcl/wait.h>
#include <rosidl_runtime_c/string_functions.h>

#include <lego_planner_msgs/srv/plan_path.h>

#define EXIT_USAGE 2
#define EXIT_NO_SERVER 3
#define EXIT_RCL 4
#define EXIT_TIMEOUT 5
// Requests one query may have in flight (the first plus resends after 1x, 2x, 4x ... --resend-after).
#define MAX_SENDS 32

typedef struct
{
  const char * service;
  const char * frame;
  const char * node_name;
  const char * queries;
  const char * out;
  double wait_s;
  double timeout_s;
  double resend_after_s;
  long depth;
} options_t;

static int64_t now_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int64_t cpu_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static void sleep_ns(int64_t ns)
{
  struct timespec ts = {.tv_sec = ns / 1000000000LL, .tv_nsec = ns % 1000000000LL};
  while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
  }
}

static int rcl_failed(const char * what, rcl_ret_t ret)
{
  fprintf(stderr, "plan_path_client: %s failed (rcl_ret_t %d): %s\n", what, (int)ret,
    rcl_get_error_string().str);
  rcl_reset_error();
  return EXIT_RCL;
}

static void usage(FILE * f)
{
  fputs(
    "usage: plan_path_client [--service NAME] [--frame ID] [--wait S] [--timeout S]\n"
    "                        [--resend-after S (0: never)] [--depth N] [--node-name NAME]\n"
    "                        [--queries FILE (default stdin)] [--out FILE]\n"
    "query lines: sx sy gx gy [syaw gyaw]\n", f);
}

static bool parse_double(const char * s, double * out)
{
  char * end = NULL;
  errno = 0;
  double v = strtod(s, &end);
  if (errno != 0 || end == s || *end != '\0' || !isfinite(v)) {
    return false;
  }
  *out = v;
  return true;
}

static int parse_args(int argc, char ** argv, options_t * o)
{
  *o = (options_t){.service = "plan_path", .frame = "map", .node_name = "lego_rcl_client",
    .queries = NULL, .out = NULL, .wait_s = 30.0, .timeout_s = 60.0, .resend_after_s = 10.0,
    .depth = 1000};
  for (int i = 1; i < argc; ++i) {
    const char * a = argv[i];
    if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
      usage(stdout);
      exit(0);
    }
    if (i + 1 >= argc) {
      fprintf(stderr, "plan_path_client: '%s' needs a value (or is unknown)\n", a);
      usage(stderr);
      return EXIT_USAGE;
    }
    const char * v = argv[++i];
    double d = 0.0;
    if (strcmp(a, "--service") == 0) {
      o->service = v;
    } else if (strcmp(a, "--frame") == 0) {
      o->frame = v;
    } else if (strcmp(a, "--node-name") == 0) {
      o->node_name = v;
    } else if (strcmp(a, "--queries") == 0) {
      o->queries = v;
    } else if (strcmp(a, "--out") == 0) {
      o->out = v;
    } else if (strcmp(a, "--wait") == 0 || strcmp(a, "--timeout") == 0 ||
      strcmp(a, "--resend-after") == 0 || strcmp(a, "--depth") == 0)
    {
      if (!parse_double(v, &d) || d < 0.0 || d > 1e6) {
        fprintf(stderr, "plan_path_client: %s needs a number in [0, 1e6], got '%s'\n", a, v);
        return EXIT_USAGE;
      }
      if (strcmp(a, "--wait") == 0) {
        o->wait_s = d;
      } else if (strcmp(a, "--timeout") == 0) {
        o->timeout_s = d;
      } else if (strcmp(a, "--resend-after") == 0) {
        o->resend_after_s = d;
      } else {
        if (d < 1.0 || d != floor(d)) {
          fprintf(stderr, "plan_path_client: --depth needs a whole number >= 1, got '%s'\n", v);
          return EXIT_USAGE;
        }
        o->depth = (long)d;
      }
    } else {
      fprintf(stderr, "plan_path_client: unknown option '%s'\n", a);
      usage(stderr);
      return EXIT_USAGE;
    }
  }
  return 0;
}

// Fill a PoseStamped at (x, y) with heading yaw in frame.
static bool set_pose(
  geometry_msgs__msg__PoseStamped * p, const char * frame, double x, double y, double yaw)
{
  if (!rosidl_runtime_c__String__assign(&p->header.frame_id, frame)) {
    return false;
  }
  p->pose.position.x = x;
  p->pose.position.y = y;
  p->pose.position.z = 0.0;
  p->pose.orientation.x = 0.0;
  p->pose.orientation.y = 0.0;
  p->pose.orientation.z = sin(yaw / 2.0);
  p->pose.orientation.w = cos(yaw / 2.0);
  return true;
}

// Parse "sx sy gx gy [syaw gyaw]"; 1 for a query, 0 for a line to skip, -1 for a malformed line.
static int parse_query(const char * line, double q[6])
{
  const char * s = line;
  while (*s == ' ' || *s == '\t') {
    ++s;
  }
  if (*s == '\0' || *s == '\n' || *s == '\r' || *s == '#') {
    return 0;
  }
  char rest = 0;
  q[4] = q[5] = 0.0;
  int n = sscanf(s, "%lf %lf %lf %lf %lf %lf %c", &q[0], &q[1], &q[2], &q[3], &q[4], &q[5], &rest);
  if (n != 4 && n != 6) {
    return -1;
  }
  for (int i = 0; i < 6; ++i) {
    if (!isfinite(q[i])) {
      return -1;
    }
  }
  return 1;
}

static void emit(FILE * out, const char * line)
{
  fputs(line, stdout);
  fflush(stdout);
  if (out) {
    fputs(line, out);
    fflush(out);
  }
}

typedef struct
{
  rcl_context_t context;
  rcl_node_t node;
  rcl_client_t client;
  rcl_wait_set_t wait_set;
} ros_t;

// One query: send, wait, take until this query's reply (resending after resend_after_s, 2x, ...).
// Returns 0 with *got set (false on timeout), or an exit code.
static int round_trip(
  ros_t * r, const options_t * o, const lego_planner_msgs__srv__PlanPath_Request * req,
  lego_planner_msgs__srv__PlanPath_Response * resp, bool * got, int64_t * elapsed_ns,
  int64_t * cpu_used_ns)
{
  int64_t seqs[MAX_SENDS];
  int nseq = 0;
  const int64_t timeout_ns = (int64_t)(o->timeout_s * 1e9);
  int64_t resend_ns = (int64_t)(o->resend_after_s * 1e9);
  *got = false;

  const int64_t c0 = cpu_ns();
  const int64_t t0 = now_ns();
  rcl_ret_t ret = rcl_send_request(&r->client, req, &seqs[nseq]);
  if (ret != RCL_RET_OK) {
    return rcl_failed("rcl_send_request", ret);
  }
  ++nseq;
  int64_t next_send = resend_ns > 0 ? t0 + resend_ns : INT64_MAX;
  const int64_t end = t0 + timeout_ns;
  for (;;) {
    int64_t now = now_ns();
    if (now >= end) {
      *elapsed_ns = now - t0;
      *cpu_used_ns = cpu_ns() - c0;
      return 0;
    }
    if (now >= next_send) {
      ret = rcl_send_request(&r->client, req, &seqs[nseq]);
      if (ret != RCL_RET_OK) {
        return rcl_failed("rcl_send_request (resend)", ret);
      }
      ++nseq;
      fprintf(stderr, "plan_path_client: no reply after %.1f s, request sent again\n",
        (now - t0) * 1e-9);
      resend_ns *= 2;
      next_send = nseq < MAX_SENDS ? now + resend_ns : INT64_MAX;
    }
    int64_t wait_until = next_send < end ? next_send : end;  // > now: both were checked above
    ret = rcl_wait_set_clear(&r->wait_set);
    if (ret != RCL_RET_OK) {
      return rcl_failed("rcl_wait_set_clear", ret);
    }
    ret = rcl_wait_set_add_client(&r->wait_set, &r->client, NULL);
    if (ret != RCL_RET_OK) {
      return rcl_failed("rcl_wait_set_add_client", ret);
    }
    ret = rcl_wait(&r->wait_set, wait_until - now);
    if (ret == RCL_RET_TIMEOUT) {
      continue;
    }
    if (ret != RCL_RET_OK) {
      return rcl_failed("rcl_wait", ret);
    }
    // Take everything that is ready: replies to other requests are dropped.
    for (;;) {
      rmw_service_info_t info;
      ret = rcl_take_response_with_info(&r->client, &info, resp);
      if (ret == RCL_RET_CLIENT_TAKE_FAILED) {
        break;
      }
      if (ret != RCL_RET_OK) {
        return rcl_failed("rcl_take_response_with_info", ret);
      }
      for (int i = 0; i < nseq; ++i) {
        if (info.request_id.sequence_number == seqs[i]) {
          *elapsed_ns = now_ns() - t0;
          *cpu_used_ns = cpu_ns() - c0;
          *got = true;
          return 0;
        }
      }
    }
  }
}

int main(int argc, char ** argv)
{
  options_t o;
  int rc = parse_args(argc, argv, &o);
  if (rc != 0) {
    return rc;
  }
  FILE * in = stdin;
  if (o.queries && !(in = fopen(o.queries, "r"))) {
    fprintf(stderr, "plan_path_client: cannot read --queries %s: %s\n", o.queries, strerror(errno));
    return EXIT_USAGE;
  }
  FILE * out = NULL;
  if (o.out && !(out = fopen(o.out, "w"))) {
    fprintf(stderr, "plan_path_client: cannot write --out %s: %s\n", o.out, strerror(errno));
    return EXIT_USAGE;
  }

  rcl_allocator_t allocator = rcl_get_default_allocator();
  ros_t r = {.context = rcl_get_zero_initialized_context(), .node = rcl_get_zero_initialized_node(),
    .client = rcl_get_zero_initialized_client(), .wait_set = rcl_get_zero_initialized_wait_set()};
  rcl_init_options_t init_options = rcl_get_zero_initialized_init_options();
  rcl_ret_t ret = rcl_init_options_init(&init_options, allocator);
  if (ret != RCL_RET_OK) {
    return rcl_failed("rcl_init_options_init", ret);
  }
  // ROS_DOMAIN_ID and ROS_AUTOMATIC_DISCOVERY_RANGE come from the environment, as in rclpy.
  ret = rcl_init(0, NULL, &init_options, &r.context);
  if (ret != RCL_RET_OK) {
    return rcl_failed("rcl_init", ret);
  }
  rcl_node_options_t node_options = rcl_node_get_default_options();
  ret = rcl_node_init(&r.node, o.node_name, "", &r.context, &node_options);
  if (ret != RCL_RET_OK) {
    return rcl_failed("rcl_node_init", ret);
  }
  rcl_client_options_t client_options = rcl_client_get_default_options();
  client_options.qos = rmw_qos_profile_services_default;
  client_options.qos.history = RMW_QOS_POLICY_HISTORY_KEEP_LAST;
  client_options.qos.depth = (size_t)o.depth;
  client_options.qos.reliability = RMW_QOS_POLICY_RELIABILITY_RELIABLE;
  client_options.qos.durability = RMW_QOS_POLICY_DURABILITY_VOLATILE;
  ret = rcl_client_init(&r.client, &r.node,
      ROSIDL_GET_SRV_TYPE_SUPPORT(lego_planner_msgs, srv, PlanPath), o.service, &client_options);
  if (ret != RCL_RET_OK) {
    return rcl_failed("rcl_client_init", ret);
  }
  ret = rcl_wait_set_init(&r.wait_set, 0, 0, 0, 1, 0, 0, &r.context, allocator);
  if (ret != RCL_RET_OK) {
    return rcl_failed("rcl_wait_set_init", ret);
  }

  const int64_t w0 = now_ns();
  for (;;) {
    bool available = false;
    ret = rcl_service_server_is_available(&r.node, &r.client, &available);
    if (ret != RCL_RET_OK) {
      return rcl_failed("rcl_service_server_is_available", ret);
    }
    if (available) {
      break;
    }
    if (now_ns() - w0 > (int64_t)(o.wait_s * 1e9)) {
      fprintf(stderr, "plan_path_client: service %s not available within %.1f s\n",
        rcl_client_get_service_name(&r.client), o.wait_s);
      return EXIT_NO_SERVER;
    }
    sleep_ns(10000000LL);
  }
  char line[512];
  snprintf(line, sizeof(line), "ready %" PRId64 "\n", now_ns() - w0);
  emit(out, line);

  lego_planner_msgs__srv__PlanPath_Request req;
  lego_planner_msgs__srv__PlanPath_Response resp;
  if (!lego_planner_msgs__srv__PlanPath_Request__init(&req) ||
    !lego_planner_msgs__srv__PlanPath_Response__init(&resp))
  {
    fprintf(stderr, "plan_path_client: cannot allocate the messages\n");
    return EXIT_RCL;
  }
  req.use_start = true;

  long index = 0, lineno = 0;
  bool any_timeout = false;
  char text[1024];
  while (fgets(text, sizeof(text), in)) {
    ++lineno;
    double q[6];
    int parsed = parse_query(text, q);
    if (parsed == 0) {
      continue;
    }
    if (parsed < 0) {
      fprintf(stderr, "plan_path_client: line %ld: expected 'sx sy gx gy [syaw gyaw]' (finite "
        "numbers), got: %s", lineno, text);
      rc = EXIT_USAGE;
      break;
    }
    if (!set_pose(&req.start, o.frame, q[0], q[1], q[4]) ||
      !set_pose(&req.goal, o.frame, q[2], q[3], q[5]))
    {
      fprintf(stderr, "plan_path_client: cannot allocate the frame id\n");
      rc = EXIT_RCL;
      break;
    }
    bool got = false;
    int64_t elapsed = 0, cpu_used = 0;
    rc = round_trip(&r, &o, &req, &resp, &got, &elapsed, &cpu_used);
    if (rc != 0) {
      break;
    }
    if (got) {
      int64_t planning_ns = (int64_t)resp.planning_time.sec * 1000000000LL +
        resp.planning_time.nanosec;
      snprintf(line, sizeof(line), "reply %ld %" PRId64 " %u %zu %" PRId64 " %" PRId64 "\n", index,
        elapsed, (unsigned)resp.error_code, resp.path.poses.size, planning_ns, cpu_used);
    } else {
      any_timeout = true;
      snprintf(line, sizeof(line), "timeout %ld %" PRId64 "\n", index, elapsed);
    }
    emit(out, line);
    ++index;
  }
  if (rc == 0 && any_timeout) {
    rc = EXIT_TIMEOUT;
  }

  lego_planner_msgs__srv__PlanPath_Request__fini(&req);
  lego_planner_msgs__srv__PlanPath_Response__fini(&resp);
  (void)rcl_wait_set_fini(&r.wait_set);
  (void)rcl_client_fini(&r.client, &r.node);
  (void)rcl_node_fini(&r.node);
  (void)rcl_shutdown(&r.context);
  (void)rcl_context_fini(&r.context);
  (void)rcl_init_options_fini(&init_options);
  if (out) {
    fclose(out);
  }
  if (in != stdin) {
    fclose(in);
  }
  return rc;
}
