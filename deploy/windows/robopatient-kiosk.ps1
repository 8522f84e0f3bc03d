# Runs the Robopatient kiosk and starts it again after a crash (Windows).
#
# Started at logon by the scheduled task that install-kiosk-task.ps1 registers (hidden window):
#   powershell.exe -NoProfile -ExecutionPolicy Bypass -WindowStyle Hidden -File robopatient-kiosk.ps1
# Log: %LOCALAPPDATA%\Robopatient\logs\kiosk.log (the kiosk's output, with a line per start and exit).
# The operator's maintenance stop (quit chord twice, exit code 3) ends it; any other exit, 0 included,
# restarts the kiosk after 3 s. Ten crashes
# within five minutes stop the loop, so a kiosk that cannot start does not spin for ever.
param(
    [string]$Bundle = (Resolve-Path (Join-Path $PSScriptRoot "..\..")).Path,
    [string]$Config = ""
)
$ErrorActionPreference = "Stop"
if (-not $Config) { $Config = Join-Path $Bundle "robopatient.toml" }
$exe = Join-Path $Bundle "robopatient.exe"
$logDir = Join-Path $env:LOCALAPPDATA "Robopatient\logs"
New-Item -ItemType Directory -Force -Path $logDir | Out-Null
$log = Join-Path $logDir "kiosk.log"
Set-Location $env:USERPROFILE  # session.data_dir is relative to the user's home folder

function Write-Log([string]$text) {
    Add-Content -Path $log -Value ("{0:yyyy-MM-dd HH:mm:ss} {1}" -f (Get-Date), $text)
}

$crashes = @()
while ($true) {
    Write-Log "starting $exe kiosk --config $Config"
    # "Continue": Windows PowerShell 5.1 turns a native program's stderr lines into errors, and
    # "Stop" would end this loop on the first warning Qt prints.
    $ErrorActionPreference = "Continue"
    & $exe kiosk --config $Config 2>&1 | ForEach-Object { Add-Content -Path $log -Value "$_" }
    $code = $LASTEXITCODE
    $ErrorActionPreference = "Stop"
    Write-Log "kiosk exited with code $code"
    if ($code -eq 3) { break }  # the operator's deliberate maintenance stop
    $now = Get-Date
    $crashes = @($crashes | Where-Object { ($now - $_).TotalMinutes -lt 5 }) + $now
    if ($crashes.Count -ge 10) {
        Write-Log "10 crashes in 5 minutes: giving up (run 'robopatient selftest' to see why)"
        exit 1
    }
    Start-Sleep -Seconds 3
}
