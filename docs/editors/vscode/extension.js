// The Protoswarm extension: starts `psc lsp` (the setting protoswarm.server.command) for every
// Protoswarm document; highlighting comes from syntaxes/protoswarm.tmLanguage.json. Plain
// JavaScript, so there is nothing to build: `npm install` here, then load the folder.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("protoswarm").get("server.command");
  client = new LanguageClient(
    "protoswarm",
    "Protoswarm",
    { command, args },
    { documentSelector: [{ scheme: "file", language: "protoswarm" }, { scheme: "untitled", language: "protoswarm" }] },
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
