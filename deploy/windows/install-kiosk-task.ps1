# Registers a Task Scheduler task that starts the Robopatient kiosk when this user logs on (Windows).
#
#   powershell -ExecutionPolicy Bypass -File deploy\windows\install-kiosk-task.ps1 [-Config FILE]
#   powershell -ExecutionPolicy Bypass -File deploy\windows\install-kiosk-task.ps1 -Remove
#
# Run it from the unpacked bundle (this file is in <bundle>\deploy\windows). The task runs
# robopatient-kiosk.ps1 in a hidden window; that script restarts the kiosk after a crash and logs to
# %LOCALAPPDATA%\Robopatient\logs\kiosk.log. No administrator rights needed (a task for this user).
param(
    [string]$Config = "",
    [switch]$Remove
)
$ErrorActionPreference = "Stop"
$TaskName = "Robopatient kiosk"
if ($Remove) {
    Unregister-ScheduledTask -TaskName $TaskName -Confirm:$false
    Write-Host "removed task '$TaskName'"
    exit 0
}
$bundle = (Resolve-Path (Join-Path $PSScriptRoot "..\..")).Path
if (-not (Test-Path (Join-Path $bundle "robopatient.exe"))) {
    throw "no robopatient.exe in $bundle: run this script from the unpacked bundle's deploy\windows folder"
}
if (-not $Config) { $Config = Join-Path $bundle "robopatient.toml" }
$Config = (Resolve-Path $Config).Path
$script = Join-Path $PSScriptRoot "robopatient-kiosk.ps1"

$action = New-ScheduledTaskAction -Execute "powershell.exe" -WorkingDirectory $env:USERPROFILE `
    -Argument "-NoProfile -ExecutionPolicy Bypass -WindowStyle Hidden -File `"$script`" -Bundle `"$bundle`" -Config `"$Config`""
$trigger = New-ScheduledTaskTrigger -AtLogOn -User "$env:USERDOMAIN\$env:USERNAME"
# No time limit (a kiosk runs all day); if the wrapper itself dies, Task Scheduler starts it again.
$settings = New-ScheduledTaskSettingsSet -ExecutionTimeLimit ([TimeSpan]::Zero) -AllowStartIfOnBatteries `
    -DontStopIfGoingOnBatteries -RestartCount 3 -RestartInterval (New-TimeSpan -Minutes 1) -StartWhenAvailable
$principal = New-ScheduledTaskPrincipal -UserId "$env:USERDOMAIN\$env:USERNAME" -LogonType Interactive -RunLevel Limited
Register-ScheduledTask -TaskName $TaskName -Action $action -Trigger $trigger -Settings $settings `
    -Principal $principal -Description "Robopatient kiosk: starts at logon, restarts after a crash" -Force | Out-Null
Write-Host "registered task '$TaskName': the kiosk starts at your next logon"
Write-Host "start it now:  Start-ScheduledTask -TaskName '$TaskName'"
Write-Host "log:           $env:LOCALAPPDATA\Robopatient\logs\kiosk.log"
