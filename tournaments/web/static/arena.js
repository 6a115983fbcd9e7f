// The page of `arena serve`: standings polled from /api/report, and one WebSocket (/ws) for replays and live
// matches. Everything the server sends is shown with textContent, never parsed as HTML.
"use strict";

const params = new URLSearchParams(location.search);
const token = params.get("token");
const STEPS_PER_S = 15;
const GAMES_LISTED = 500; // rows of the games table; any other game is replayed by its label
const RIGHT_PADDLE_X = 141; // a column of the right (green) paddle in the 160-wide frame; the left one's is 17
const LEFT_PADDLE_X = 17;
const COURT_TOP = 34, COURT_BOTTOM = 194; // the rows between the walls

const $ = (id) => document.getElementById(id);
const canvas = $("screen");
const context = canvas.getContext("2d", { willReadFrequently: true });

function withToken(path) {
  if (!token) return path;
  return path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token);
}

function showMessage(text) {
  const box = $("message");
  box.textContent = text;
  box.hidden = !text;
}

function cell(row, text) {
  const td = document.createElement("td");
  td.textContent = text;
  row.appendChild(td);
  return td;
}

function number(value, digits) {
  return value === null || value === undefined ? "-" : value.toFixed(digits);
}

// -- tabs ---------------------------------------------------------------------------------------------------
for (const button of document.querySelectorAll(".tab")) {
  button.addEventListener("click", () => showTab(button.dataset.tab));
}
function showTab(name) {
  for (const button of document.querySelectorAll(".tab")) button.classList.toggle("active", button.dataset.tab === name);
  for (const panel of document.querySelectorAll(".panel")) panel.hidden = panel.id !== name;
}

// -- standings ----------------------------------------------------------------------------------------------
let chosenTournament = null; // null: the latest
let etag = null;
let lastReport = null;

async function loadReport() {
  const path = "/api/report" + (chosenTournament === null ? "" : "?tournament=" + chosenTournament);
  let response;
  try {
    response = await fetch(withToken(path), { headers: etag ? { "If-None-Match": etag } : {} });
  } catch (error) {
    $("report-status").textContent = "the server does not answer";
    return;
  }
  if (response.status === 304) return;
  const body = await response.json();
  if (!response.ok) {
    $("report-status").textContent = body.error;
    return;
  }
  etag = response.headers.get("ETag");
  lastReport = body.report;
  drawReport(body.report, body.tournaments);
}

function drawReport(report, tournaments) {
  const select = $("tournament");
  const shown = String(report.tournament.id);
  select.replaceChildren();
  for (const held of tournaments) {
    const option = document.createElement("option");
    option.value = String(held.id);
    option.textContent = `${held.id}: ${held.players.join(", ")}`;
    select.appendChild(option);
  }
  select.value = shown;
  const t = report.tournament;
  $("report-status").textContent =
    `${t.matches_finished} of ${t.matches_scheduled} matches finished · updated ${new Date().toLocaleTimeString()}`;

  const standings = $("standings-table").tBodies[0];
  standings.replaceChildren();
  for (const s of report.standings) {
    const row = standings.insertRow();
    row.dataset.player = s.player;
    cell(row, s.rank);
    cell(row, s.player);
    cell(row, number(s.rating, 0));
    cell(row, `${number(s.rating_low, 0)} – ${number(s.rating_high, 0)}`);
    cell(row, `${s.wins}-${s.draws}-${s.losses}`);
    cell(row, `${s.points_for}:${s.points_against}`);
    cell(row, number(s.mean_game_reward, 2));
    cell(row, `${number(s.mean_game_reward_low, 2)} – ${number(s.mean_game_reward_high, 2)}`);
  }
  const pairs = $("head-to-head").tBodies[0];
  pairs.replaceChildren();
  for (const h of report.head_to_head) {
    const row = pairs.insertRow();
    cell(row, h.player);
    cell(row, h.opponent);
    cell(row, `${h.wins}-${h.draws}-${h.losses}`);
    cell(row, `${h.points_for}:${h.points_against}`);
  }
  const evidence = $("pairings").tBodies[0];
  evidence.replaceChildren();
  for (const p of report.pairings) {
    const row = evidence.insertRow();
    cell(row, p.players.join(" vs "));
    cell(row, p.games);
    cell(row, p.distinct_games);
    cell(row, p.pentanomial ? p.pentanomial.join("-") : "-");
  }
  drawGames(report);
}

function drawGames(report) {
  const body = $("games-table").tBodies[0];
  body.replaceChildren();
  let listed = 0, total = 0;
  report.matches.forEach((match, m) => {
    match.games.forEach((game, g) => {
      total += 1;
      if (listed >= GAMES_LISTED) return;
      listed += 1;
      const label = `${m + 1}/${g + 1}`;
      const row = body.insertRow();
      cell(row, label);
      cell(row, match.right);
      cell(row, match.left);
      cell(row, `${game.points.right}-${game.points.left}`);
      cell(row, game.steps);
      const button = document.createElement("button");
      button.type = "button";
      button.textContent = "replay";
      button.addEventListener("click", () => startReplay(label));
      row.insertCell().appendChild(button);
    });
  });
  $("games-more").hidden = listed === total;
  $("games-more").textContent = `${total - listed} more games: replay one by its label (match/game)`;
}

$("tournament").addEventListener("change", (event) => {
  chosenTournament = Number(event.target.value);
  etag = null;
  loadReport();
});
setInterval(loadReport, 2000);
loadReport();

// -- the screen: frames of a replay (kept, played at a speed) or of a live match (drawn as they come) -------------
const screen = {
  mode: "idle", // "replay" or "live"
  frames: [], // a replay's frames, as Blobs
  shown: -1,
  playing: true,
  speed: 1,
  clock: 0, // the frame to show, fractional
  last: null, // the time of the last animation frame
  drawn: 0, // frames drawn, for the tests and the latency benchmark
  result: null, // the replay's last message
};
let decoding = Promise.resolve();

function draw(blob, index) {
  decoding = decoding.then(async () => {
    const bitmap = await createImageBitmap(blob);
    context.drawImage(bitmap, 0, 0);
    bitmap.close();
    screen.drawn += 1;
    document.dispatchEvent(new CustomEvent("arena-frame", { detail: { index, at: performance.now() } }));
  });
}

function showFrame(index) {
  if (index < 0 || index >= screen.frames.length || index === screen.shown) return;
  screen.shown = index;
  draw(screen.frames[index], index);
  $("scrubber").value = String(index);
  $("step").textContent = `step ${index} / ${Math.max(0, screen.frames.length - 1)}`;
  if (index === screen.frames.length - 1 && screen.result) $("screen-status").textContent = screen.result;
}

function tick(now) {
  if (screen.mode === "replay" && screen.playing && screen.last !== null) {
    screen.clock = Math.min(screen.clock + ((now - screen.last) / 1000) * STEPS_PER_S * screen.speed,
      screen.frames.length - 1);
    showFrame(Math.floor(screen.clock));
  }
  screen.last = now;
  requestAnimationFrame(tick);
}
requestAnimationFrame(tick);

$("play-pause").addEventListener("click", () => {
  screen.playing = !screen.playing;
  if (screen.playing && screen.shown >= screen.frames.length - 1) screen.clock = 0;
  $("play-pause").textContent = screen.playing ? "Pause" : "Play";
});
$("replay-speed").addEventListener("change", (event) => { screen.speed = Number(event.target.value); });
$("scrubber").addEventListener("input", (event) => {
  screen.playing = false;
  $("play-pause").textContent = "Play";
  screen.clock = Number(event.target.value);
  showFrame(screen.clock);
});

// The row of the middle of a paddle on the canvas (null: not on the court), read from its pixels.
function paddleRow(side) {
  const x = side === "right" ? RIGHT_PADDLE_X : LEFT_PADDLE_X;
  const column = context.getImageData(x, COURT_TOP, 1, COURT_BOTTOM - COURT_TOP).data;
  const red = side === "right" ? 92 : 213;
  let top = null, bottom = null;
  for (let row = 0; row < COURT_BOTTOM - COURT_TOP; row += 1) {
    if (column[row * 4] === red) {
      if (top === null) top = row;
      bottom = row;
    }
  }
  return top === null ? null : COURT_TOP + (top + bottom) / 2;
}

// -- the socket -------------------------------------------------------------------------------------------
let socket = null;
let opened = null;

function connect() {
  const address = (location.protocol === "https:" ? "wss://" : "ws://") + location.host + withToken("/ws");
  socket = new WebSocket(address);
  socket.binaryType = "blob";
  const current = socket;
  opened = new Promise((resolve) => current.addEventListener("open", resolve, { once: true }));
  socket.addEventListener("message", (event) => onMessage(current, event));
  socket.addEventListener("close", (event) => {
    if (current !== socket) return;
    showMessage(event.reason || "the connection to the server was lost; reload the page");
  });
  return opened;
}

async function send(message) {
  if (socket === null || socket.readyState > WebSocket.OPEN) connect();
  await opened;
  socket.send(JSON.stringify(message));
}

function onMessage(from, event) {
  if (from !== socket) return;
  if (typeof event.data !== "string") {
    if (screen.mode === "replay") {
      screen.frames.push(event.data);
      $("scrubber").max = String(screen.frames.length - 1);
      if (screen.shown < 0) showFrame(0);
      else $("step").textContent = `step ${screen.shown} / ${screen.frames.length - 1}`;
    } else if (screen.mode === "live") {
      draw(event.data, screen.drawn);
    }
    return;
  }
  const message = JSON.parse(event.data);
  const status = $("screen-status");
  switch (message.type) {
    case "error":
      showMessage(message.message);
      break;
    case "replay":
      status.textContent = `replaying game ${message.game} of tournament ${message.tournament}: ` +
        `${message.right} (right) vs ${message.left} (left)`;
      break;
    case "replayed": {
      const p = message.points, s = message.stored.points;
      screen.result = `final score ${p.right}-${p.left} in ${message.steps} steps; stored ` +
        `${s.right}-${s.left} in ${message.stored.steps}: ` + (message.same ? "the same game" : "a different game");
      if (screen.shown === screen.frames.length - 1) status.textContent = screen.result;
      break;
    }
    case "match":
      status.textContent = `match ${message.match}: ${message.right} (right) vs ${message.left} (left), ` +
        `to ${message.points}` + (message.free_seats.length ? ` · waiting for ${message.free_seats.join(", ")}` : "");
      break;
    case "seat":
      status.textContent += ` · you play ${message.side}: ↑/↓ or W/S`;
      break;
    case "game":
      status.textContent = `match ${message.match}, game ${message.game}: ` +
        `${message.points.right}-${message.points.left} in ${message.steps} steps`;
      break;
    case "ended":
      status.textContent += message.stored === null ? " · the match is over" :
        ` · stored as tournament ${message.stored} of ${message.file}`;
      etag = null;
      loadReport();
      break;
    case "abandoned":
      showMessage(message.message);
      break;
    case "matches":
      drawMatches(message.matches);
      break;
  }
}

// -- replays ------------------------------------------------------------------------------------------------
async function startReplay(label) {
  showMessage("");
  if (socket !== null) socket.close(); // a replay still streaming stops with its socket
  connect();
  screen.mode = "replay";
  screen.frames = [];
  $("player-controls").hidden = false;
  screen.shown = -1;
  screen.clock = 0;
  screen.result = null;
  screen.playing = true;
  $("play-pause").textContent = "Pause";
  $("screen-status").textContent = "";
  const tournament = lastReport === null ? null : lastReport.tournament.id;
  await send({ type: "replay", tournament, game: label });
}
$("replay-button").addEventListener("click", () => startReplay($("game-label").value.trim()));

// -- live matches -------------------------------------------------------------------------------------------
function goLive() {
  showMessage("");
  if (socket !== null) socket.close();
  connect();
  screen.mode = "live";
  screen.frames = [];
  $("player-controls").hidden = true; // a live match plays at its own speed
  $("screen-status").textContent = "";
  showTab("live");
}

$("start-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  goLive();
  await send({
    type: "start", right: $("right-spec").value.trim(), left: $("left-spec").value.trim(),
    points: Number($("points").value), games: Number($("live-games").value), speed: Number($("live-speed").value),
    seed: Math.floor(Math.random() * 2 ** 31), // each match its own openings; the stored seed replays it
  });
  canvas.focus();
});

function drawMatches(matches) {
  const list = $("matches");
  list.replaceChildren();
  for (const m of matches) {
    const item = document.createElement("li");
    item.textContent = `${m.match}: ${m.right} vs ${m.left} (${m.state}) `;
    const watch = document.createElement("button");
    watch.type = "button";
    watch.textContent = "watch";
    watch.addEventListener("click", () => { goLive(); send({ type: "watch", match: m.match }); });
    item.appendChild(watch);
    for (const side of m.free_seats) {
      const take = document.createElement("button");
      take.type = "button";
      take.textContent = `play ${side}`;
      take.addEventListener("click", () => { goLive(); send({ type: "seat", match: m.match, side }); });
      item.appendChild(take);
    }
    list.appendChild(item);
  }
}
async function listMatches() {
  if (socket !== null && socket.readyState === WebSocket.OPEN) {
    socket.send(JSON.stringify({ type: "matches" }));
  }
}
setInterval(listMatches, 2000);

const held = { up: false, down: false };
const KEYS = { ArrowUp: "up", w: "up", W: "up", ArrowDown: "down", s: "down", S: "down" };
function onKey(event, down) {
  const key = KEYS[event.key];
  if (key === undefined || screen.mode !== "live" || event.target.tagName === "INPUT") return;
  event.preventDefault();
  if (held[key] === down) return;
  held[key] = down;
  if (socket !== null && socket.readyState === WebSocket.OPEN) {
    socket.send(JSON.stringify({ type: "keys", up: held.up, down: held.down }));
  }
}
document.addEventListener("keydown", (event) => onKey(event, true));
document.addEventListener("keyup", (event) => onKey(event, false));

// A page opened at ?match=N (and &seat=right or left) watches that match (and takes that seat).
if (params.has("match")) {
  const match = Number(params.get("match"));
  const side = params.get("seat");
  goLive();
  send(side ? { type: "seat", match, side } : { type: "watch", match }).then(
    () => socket.send(JSON.stringify({ type: "matches" })));
} else {
  connect().then(() => socket.send(JSON.stringify({ type: "matches" })));
}

window.arena = { screen, paddleRow, send, get socket() { return socket; } };
