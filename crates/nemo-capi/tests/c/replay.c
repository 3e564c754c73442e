/* A C program on nemo's C ABI: replays frames from a text file (one frame per line: time, then
 * head, left and right poses as px py pz qx qy qz qw, then the two tracked flags) through one
 * session and prints the FNV-1a 64 digest of every body's bits in `nemo run --digest`'s order
 * (local rotations, root, joints), and checks that bad calls are refused with a message.
 * Usage: replay WEIGHTS FRAMES.txt FIT */
#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "nemo.h"

static uint64_t digest = 0xcbf29ce484222325ULL;

static void fold(const float *v, size_t n) {
  for (size_t i = 0; i < n; i++) {
    uint32_t bits;
    memcpy(&bits, &v[i], 4);
    for (int b = 0; b < 4; b++) {
      digest ^= (bits >> (8 * b)) & 0xff;
      digest *= 0x100000001b3ULL;
    }
  }
}

static int expect_error(NemoStatus got, NemoStatus want, const char *what) {
  char message[512];
  size_t n = nemo_last_error(message, sizeof message);
  if (got != want || n == 0) {
    fprintf(stderr, "%s: status %d (wanted %d), message '%s'\n", what, (int)got, (int)want, message);
    return 1;
  }
  printf("refused as expected: %s: %s\n", what, message);
  return 0;
}

static int read_pose(FILE *f, NemoPose *p) {
  return fscanf(f, "%f %f %f %f %f %f %f", &p->position[0], &p->position[1], &p->position[2], &p->rotation[0],
                &p->rotation[1], &p->rotation[2], &p->rotation[3]) == 7;
}

int main(int argc, char **argv) {
  if (argc < 4 || argc > 6) {
    fprintf(stderr, "usage: replay WEIGHTS FRAMES.txt FIT [REENTRY_EASING_FRAMES [SMOOTHING]]\n");
    return 2;
  }
  if (nemo_abi_version() != NEMO_ABI_VERSION) return 3;
  NemoModel *model = NULL;
  int bad = 0;
  bad |= expect_error(nemo_model_load("/no/such/weights.pt", &model), NEMO_STATUS_LOAD, "a missing checkpoint");
  bad |= expect_error(nemo_model_load(NULL, &model), NEMO_STATUS_NULL_POINTER, "a null path");
  if (nemo_model_load(argv[1], &model) != NEMO_STATUS_OK) {
    char message[512];
    nemo_last_error(message, sizeof message);
    fprintf(stderr, "load: %s\n", message);
    return 1;
  }
  NemoSession *session = NULL;
  bad |= expect_error(nemo_session_new(model, 9, &session), NEMO_STATUS_SETTING, "fit mode 9");
  if (nemo_session_new(model, (uint32_t)atoi(argv[3]), &session) != NEMO_STATUS_OK) return 1;
  /* Sessions keep the weights: the model can go first. */
  nemo_model_free(model);
  bad |= expect_error(nemo_session_set_user_height(session, 7.0f), NEMO_STATUS_SETTING, "a 7 m user");
  bad |= expect_error(nemo_session_set_reentry_easing(session, 121), NEMO_STATUS_SETTING, "a 121-frame easing");
  bad |= expect_error(nemo_session_set_output_smoothing(session, 1.5f), NEMO_STATUS_SETTING, "smoothing at 1.5");
  if (argc >= 5 && nemo_session_set_reentry_easing(session, (uint32_t)atoi(argv[4])) != NEMO_STATUS_OK) return 1;
  if (argc == 6 && nemo_session_set_output_smoothing(session, (float)atof(argv[5])) != NEMO_STATUS_OK) return 1;
  FILE *f = fopen(argv[2], "r");
  if (!f) return 1;
  NemoFrame frame;
  NemoBody body;
  double t;
  size_t frames = 0;
  while (fscanf(f, "%lf", &t) == 1) {
    int l, r;
    if (!read_pose(f, &frame.head) || !read_pose(f, &frame.left_hand) || !read_pose(f, &frame.right_hand) ||
        fscanf(f, "%d %d", &l, &r) != 2) {
      fprintf(stderr, "frame %zu: malformed line\n", frames);
      return 1;
    }
    frame.left_tracked = (uint8_t)l;
    frame.right_tracked = (uint8_t)r;
    if (nemo_session_step(session, t, &frame, sizeof frame, &body, sizeof body) != NEMO_STATUS_OK) return 1;
    fold(&body.local_rotations[0][0], NEMO_JOINTS * 4);
    fold(body.root, 3);
    fold(&body.joints[0][0], NEMO_JOINTS * 3);
    frames++;
  }
  fclose(f);
  bad |= expect_error(nemo_session_step(session, t + 1.0, &frame, sizeof frame - 4, &body, sizeof body),
                      NEMO_STATUS_WRONG_SIZE, "a short NemoFrame");
  bad |= expect_error(nemo_session_step(session, t + 1.0, NULL, sizeof frame, &body, sizeof body),
                      NEMO_STATUS_NULL_POINTER, "a null frame");
  nemo_session_free(session);
  printf("digest: %016" PRIx64 " over %zu frames\n", digest, frames);
  return bad;
}
