/* xdnd_drop WINDOW FILE...: drops files on an X window the way a file manager does, through the
 * XDND protocol (version 5): XdndEnter offering text/uri-list, XdndPosition over the window's
 * centre, XdndStatus back (must accept), XdndDrop, the target's selection request answered with
 * the files' file:// URIs, XdndFinished back (must report success). Exits 0 only if every step
 * happened; prints what went wrong otherwise. For pmview's window test (xdotool has no XDND). */
#include <X11/Xatom.h>
#include <X11/Xlib.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <time.h>

static Display* dpy;
static Atom a_aware, a_enter, a_position, a_status, a_drop, a_finished, a_selection, a_copy, a_uri_list;

static void send_xdnd(Window target, Atom type, long l0, long l1, long l2, long l3, long l4) {
  XEvent e;
  memset(&e, 0, sizeof e);
  e.xclient.type = ClientMessage;
  e.xclient.display = dpy;
  e.xclient.window = target;
  e.xclient.message_type = type;
  e.xclient.format = 32;
  e.xclient.data.l[0] = l0;
  e.xclient.data.l[1] = l1;
  e.xclient.data.l[2] = l2;
  e.xclient.data.l[3] = l3;
  e.xclient.data.l[4] = l4;
  XSendEvent(dpy, target, False, NoEventMask, &e);
  XFlush(dpy);
}

/* The next event for the source window, or 0 after `seconds`. */
static int next_event(XEvent* e, double seconds) {
  struct timespec start, now;
  clock_gettime(CLOCK_MONOTONIC, &start);
  for (;;) {
    while (XPending(dpy)) {
      XNextEvent(dpy, e);
      return 1;
    }
    clock_gettime(CLOCK_MONOTONIC, &now);
    double left = seconds - (double)(now.tv_sec - start.tv_sec) - 1e-9 * (double)(now.tv_nsec - start.tv_nsec);
    if (left <= 0) return 0;
    int fd = ConnectionNumber(dpy);
    fd_set set;
    FD_ZERO(&set);
    FD_SET(fd, &set);
    struct timeval tv = {0, 50000};
    select(fd + 1, &set, NULL, NULL, &tv);
  }
}

/* file:// URI of an absolute path, bytes outside [A-Za-z0-9/._-] percent-encoded. */
static void append_uri(char* out, size_t size, const char* path) {
  size_t n = strlen(out);
  n += (size_t)snprintf(out + n, size - n, "file://");
  for (const unsigned char* p = (const unsigned char*)path; *p && n + 4 < size; ++p) {
    if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || strchr("/._-", *p))
      out[n++] = (char)*p;
    else
      n += (size_t)snprintf(out + n, size - n, "%%%02X", *p);
  }
  if (n + 3 < size) out[n++] = '\r', out[n++] = '\n';
  out[n] = 0;
}

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: xdnd_drop WINDOW FILE...\n");
    return 2;
  }
  dpy = XOpenDisplay(NULL);
  if (!dpy) {
    fprintf(stderr, "xdnd_drop: cannot open display\n");
    return 1;
  }
  Window target = (Window)strtoul(argv[1], NULL, 0);
  a_aware = XInternAtom(dpy, "XdndAware", False);
  a_enter = XInternAtom(dpy, "XdndEnter", False);
  a_position = XInternAtom(dpy, "XdndPosition", False);
  a_status = XInternAtom(dpy, "XdndStatus", False);
  a_drop = XInternAtom(dpy, "XdndDrop", False);
  a_finished = XInternAtom(dpy, "XdndFinished", False);
  a_selection = XInternAtom(dpy, "XdndSelection", False);
  a_copy = XInternAtom(dpy, "XdndActionCopy", False);
  a_uri_list = XInternAtom(dpy, "text/uri-list", False);

  Atom type;
  int format;
  unsigned long count, after;
  unsigned char* data = NULL;
  if (XGetWindowProperty(dpy, target, a_aware, 0, 1, False, XA_ATOM, &type, &format, &count, &after, &data) != Success ||
      count != 1) {
    fprintf(stderr, "xdnd_drop: window 0x%lx is not XdndAware\n", (unsigned long)target);
    return 1;
  }
  long version = *(long*)data < 5 ? *(long*)data : 5;
  XFree(data);

  char uris[8192] = "";
  for (int i = 2; i < argc; ++i) append_uri(uris, sizeof uris, argv[i]);

  Window source = XCreateSimpleWindow(dpy, DefaultRootWindow(dpy), 0, 0, 1, 1, 0, 0, 0);
  XSetSelectionOwner(dpy, a_selection, source, CurrentTime);
  XWindowAttributes wa;
  XGetWindowAttributes(dpy, target, &wa);
  int x, y;
  Window child;
  XTranslateCoordinates(dpy, target, DefaultRootWindow(dpy), wa.width / 2, wa.height / 2, &x, &y, &child);

  send_xdnd(target, a_enter, (long)source, version << 24, (long)a_uri_list, 0, 0);
  send_xdnd(target, a_position, (long)source, 0, ((long)x << 16) | y, CurrentTime, (long)a_copy);
  XEvent e;
  int accepted = -1, finished = -1, requested = 0;
  while (accepted < 0 && next_event(&e, 10))
    if (e.type == ClientMessage && e.xclient.message_type == a_status) accepted = (int)(e.xclient.data.l[1] & 1);
  if (accepted != 1) {
    fprintf(stderr, "xdnd_drop: %s\n", accepted < 0 ? "no XdndStatus from the window" : "the window refused text/uri-list");
    return 1;
  }
  send_xdnd(target, a_drop, (long)source, 0, CurrentTime, 0, 0);
  while (finished < 0 && next_event(&e, 10)) {
    if (e.type == SelectionRequest) {  /* the target asks for the data */
      XSelectionRequestEvent* r = &e.xselectionrequest;
      XEvent reply;
      memset(&reply, 0, sizeof reply);
      reply.xselection.type = SelectionNotify;
      reply.xselection.requestor = r->requestor;
      reply.xselection.selection = r->selection;
      reply.xselection.target = r->target;
      reply.xselection.time = r->time;
      reply.xselection.property = None;
      if (r->target == a_uri_list) {
        XChangeProperty(dpy, r->requestor, r->property, a_uri_list, 8, PropModeReplace, (unsigned char*)uris, (int)strlen(uris));
        reply.xselection.property = r->property;
        requested = 1;
      }
      XSendEvent(dpy, r->requestor, False, NoEventMask, &reply);
      XFlush(dpy);
    } else if (e.type == ClientMessage && e.xclient.message_type == a_finished) {
      /* XDND 5 puts success in bit 0; GLFW 3.3 sends the byte count it read (0: nothing). */
      finished = version >= 5 ? e.xclient.data.l[1] != 0 : 1;
    }
  }
  if (!requested || finished != 1) {
    fprintf(stderr, "xdnd_drop: %s\n", !requested ? "the window never asked for the files"
                                       : finished < 0 ? "no XdndFinished from the window" : "the drop failed");
    return 1;
  }
  printf("dropped %s", uris);
  XDestroyWindow(dpy, source);
  XCloseDisplay(dpy);
  return 0;
}
