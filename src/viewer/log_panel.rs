//! The viewer's log: every message (a file opened, a warning from the builder, an export
//! written) and every error, kept with its time and level, listed in the *Log* panel and
//! shown as a toast over the viewport that fades, so nothing needs reading the terminal.
//! The app keeps pushing plain strings into `GlintApp::messages` and setting `error`; the
//! log follows both once a frame.

use egui::{Color32, Ui};
use std::time::{Duration, Instant};

/// How long a toast stays, and how much of that it spends fading out.
const TOAST_SHOW: Duration = Duration::from_secs(6);
const TOAST_FADE: Duration = Duration::from_secs(1);
/// Toasts shown at once (the newest); the log panel lists everything.
const MAX_TOASTS: usize = 4;
/// Entries kept; older ones are dropped (a long run of edits stays small).
const MAX_ENTRIES: usize = 500;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Error,
}

impl Level {
    /// A message's level from its wording: the builder's warnings start with `warning:`.
    fn of_message(text: &str) -> Level {
        if text.starts_with("warning:") {
            Level::Warning
        } else {
            Level::Info
        }
    }

    fn color(self) -> Color32 {
        match self {
            Level::Info => Color32::from_gray(210),
            Level::Warning => Color32::from_rgb(240, 200, 90),
            Level::Error => Color32::from_rgb(255, 110, 110),
        }
    }
}

#[derive(Clone, Debug)]
pub struct LogEntry {
    pub at: Instant,
    pub level: Level,
    pub text: String,
}

#[derive(Default)]
pub struct LogState {
    pub entries: Vec<LogEntry>,
    /// Messages already taken from the app's list, and the error last seen.
    messages_seen: usize,
    last_error: Option<String>,
}

impl LogState {
    /// Takes the messages added since the last frame and a new error into the log.
    pub fn follow(&mut self, messages: &[String], error: Option<&String>, now: Instant) {
        if messages.len() < self.messages_seen {
            // The list was cleared: start over from its beginning.
            self.messages_seen = 0;
        }
        for m in &messages[self.messages_seen..] {
            self.push(Level::of_message(m), m.clone(), now);
        }
        self.messages_seen = messages.len();
        if error != self.last_error.as_ref() {
            if let Some(e) = error {
                self.push(Level::Error, e.clone(), now);
            }
            self.last_error = error.cloned();
        }
    }

    fn push(&mut self, level: Level, text: String, at: Instant) {
        self.entries.push(LogEntry { at, level, text });
        if self.entries.len() > MAX_ENTRIES {
            self.entries.drain(..self.entries.len() - MAX_ENTRIES);
        }
    }

    /// The toasts to show at `now`, newest last, with their opacity in (0, 1].
    pub fn toasts(&self, now: Instant) -> Vec<(&LogEntry, f32)> {
        let mut live: Vec<(&LogEntry, f32)> = self
            .entries
            .iter()
            .rev()
            .take(MAX_TOASTS)
            .filter_map(|e| {
                let age = now.saturating_duration_since(e.at);
                let left = TOAST_SHOW.checked_sub(age)?;
                Some((e, (left.as_secs_f32() / TOAST_FADE.as_secs_f32()).min(1.0)))
            })
            .collect();
        live.reverse();
        live
    }

    /// The toasts in the bottom-right corner of `rect`; asks for repaints while they fade.
    pub fn toasts_ui(&self, ctx: &egui::Context, rect: egui::Rect) {
        let toasts = self.toasts(Instant::now());
        if toasts.is_empty() {
            return;
        }
        egui::Area::new(egui::Id::unique("glint-toasts"))
            .order(egui::Order::Foreground)
            .pivot(egui::Align2::RIGHT_BOTTOM)
            .fixed_pos(rect.right_bottom() - egui::vec2(12.0, 12.0))
            .interactable(false)
            .show(ctx, |ui| {
                ui.set_max_width(420.0);
                for (e, alpha) in toasts {
                    let fill = Color32::from_black_alpha((200.0 * alpha) as u8);
                    egui::Frame::new()
                        .fill(fill)
                        .corner_radius(4.0)
                        .inner_margin(8.0)
                        .show(ui, |ui| {
                            ui.colored_label(e.level.color().gamma_multiply(alpha), &e.text);
                        });
                    ui.add_space(4.0);
                }
            });
        ctx.request_repaint_after(Duration::from_millis(50));
    }

    /// The *Log* panel: every entry with its age, newest first, and *Clear*.
    pub fn log_ui(&mut self, ui: &mut Ui) {
        if self.entries.is_empty() {
            ui.weak("Nothing yet: opened files, warnings and errors are listed here.");
            return;
        }
        if ui.small_button("Clear").clicked() {
            self.entries.clear();
            return;
        }
        let now = Instant::now();
        for e in self.entries.iter().rev() {
            let age = now.saturating_duration_since(e.at).as_secs();
            ui.horizontal_wrapped(|ui| {
                ui.weak(format!("{:>2}:{:02}", age / 60, age % 60));
                ui.colored_label(e.level.color(), &e.text);
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_and_errors_enter_the_log_once_with_their_level() {
        let mut log = LogState::default();
        let t0 = Instant::now();
        let mut messages = vec!["opened a.toml".to_string()];
        log.follow(&messages, None, t0);
        messages.push("warning: objects[1]: no texture coordinates".into());
        let error = Some("scene.toml:3:1: bad".to_string());
        log.follow(&messages, error.as_ref(), t0);
        log.follow(&messages, error.as_ref(), t0);
        let levels: Vec<Level> = log.entries.iter().map(|e| e.level).collect();
        assert_eq!(levels, [Level::Info, Level::Warning, Level::Error]);
        // The same error set again after being cleared is a new entry.
        log.follow(&messages, None, t0);
        log.follow(&messages, error.as_ref(), t0);
        assert_eq!(log.entries.len(), 4);
    }

    #[test]
    fn toasts_fade_and_go() {
        let mut log = LogState::default();
        let t0 = Instant::now();
        log.follow(&["one".to_string()], None, t0);
        assert_eq!(log.toasts(t0).len(), 1);
        assert_eq!(log.toasts(t0)[0].1, 1.0);
        let fading = log.toasts(t0 + TOAST_SHOW - TOAST_FADE / 2)[0].1;
        assert!((fading - 0.5).abs() < 0.01, "{fading}");
        assert!(log.toasts(t0 + TOAST_SHOW + Duration::from_millis(1)).is_empty());
        // Only the newest few at once; the log keeps all.
        let many: Vec<String> = (0..10).map(|i| format!("m{i}")).collect();
        log.follow(&many, None, t0);
        let shown = log.toasts(t0);
        assert_eq!(shown.len(), MAX_TOASTS);
        assert_eq!(shown.last().map(|(e, _)| e.text.as_str()), Some("m9"));
    }
}
